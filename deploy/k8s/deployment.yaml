# deployment.yaml — polydepd replicas behind a ClusterIP Service (service.yaml).
#
# Each replica serves from its own SQLite copy of the merged map database: an init container copies
# polydep.db from the read-only "polydep-maps" volume (filled by precompute-job.yaml + merge-job.yaml)
# into the pod's emptyDir. SQLite's WAL needs a local disk, so the database itself is never on the network
# volume (docs/deploy.md). Points a replica solves on demand stay in its copy until it restarts;
# a shared PostgreSQL cache is the step after this one (docs/deploy.md, "Scaling").
# Image: deploy/Dockerfile (user 10001, binaries in /usr/local/bin).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: polydepd
  labels: {app.kubernetes.io/name: polydepd}
spec:
  replicas: 2
  selector:
    matchLabels: {app.kubernetes.io/name: polydepd}
  template:
    metadata:
      labels: {app.kubernetes.io/name: polydepd}
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile: {type: RuntimeDefault}
      initContainers:
        - name: seed-cache
          image: polydep:latest
          command: ["/bin/sh", "-c"]
          args:
            - if [ -f /maps/polydep.db ]; then cp /maps/polydep.db /var/lib/polydep/polydep.db; fi;
              exec /usr/local/bin/polydepd --migrate-only --db /var/lib/polydep/polydep.db
          securityContext: &hardened
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: ["ALL"]}
          volumeMounts:
            - {name: maps, mountPath: /maps, readOnly: true}
            - {name: state, mountPath: /var/lib/polydep}
      containers:
        - name: polydepd
          image: polydep:latest
          args: ["--listen", "0.0.0.0:8080", "--db", "/var/lib/polydep/polydep.db", "--mesh", "standard"]
          ports:
            - {name: http, containerPort: 8080}
          readinessProbe:
            httpGet: {path: /readyz, port: http}
            periodSeconds: 5
          livenessProbe:
            httpGet: {path: /healthz, port: http}
            periodSeconds: 10
            failureThreshold: 3
          resources:
            requests: {cpu: "1", memory: 512Mi}
            limits: {memory: 2Gi}
          securityContext: *hardened
          volumeMounts:
            - {name: state, mountPath: /var/lib/polydep}
            - {name: tmp, mountPath: /tmp}
      terminationGracePeriodSeconds: 30
      volumes:
        - name: maps
          persistentVolumeClaim: {claimName: polydep-maps, readOnly: true}
        - name: state
          emptyDir: {sizeLimit: 4Gi}
        - name: tmp
          emptyDir: {medium: Memory, sizeLimit: 64Mi}
