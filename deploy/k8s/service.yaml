# service.yaml — one stable address for the polydepd replicas (deployment.yaml). Put an Ingress (nginx
# ingress controller, with the cache settings of deploy/nginx.conf) or the deploy/nginx.conf proxy in front.
apiVersion: v1
kind: Service
metadata:
  name: polydepd
  labels: {app.kubernetes.io/name: polydepd}
spec:
  type: ClusterIP
  selector: {app.kubernetes.io/name: polydepd}
  ports:
    - {name: http, port: 80, targetPort: http}
