# precompute-job.yaml — one eta map computed as N shards by an Indexed Job: pod i gets
# JOB_COMPLETION_INDEX=i and computes every Nth grid point (polydep map --shard i/N) into a SQLite file on
# its local emptyDir, then moves the finished file onto the shared volume (maps-pvc.yaml) under a
# temporary name and renames it, so a half-written shard is never merged. A failed index is retried with
# the same index; it starts from its published shard if there is one (points already there are skipped).
#
#   kubectl apply -f deploy/k8s/maps-pvc.yaml -f deploy/k8s/precompute-job.yaml
#   kubectl wait --for=condition=complete --timeout=24h job/polydep-precompute
#   kubectl apply -f deploy/k8s/merge-job.yaml
#
# Keep completions and the N in --shard equal, and --mesh equal to the Deployment's. The grid is the same on
# every pod: here the seed paper's Fig. 5 map (density 2.95-10.95 g/cm3, diameter 10-50 um, 200/300/400 m/s,
# 243 points), the map polydepd serves at GET /v1/maps/pa6 and would otherwise solve itself on first start.
apiVersion: batch/v1
kind: Job
metadata:
  name: polydep-precompute
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 4
  backoffLimitPerIndex: 2   # Kubernetes >= 1.29; drop it on older clusters (backoffLimit then applies)
  backoffLimit: 16
  template:
    spec:
      restartPolicy: Never
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile: {type: RuntimeDefault}
      containers:
        - name: shard
          image: polydep:latest
          command: ["/bin/sh", "-c"]
          args:
            - set -e;
              i="$JOB_COMPLETION_INDEX"; n=8;
              if [ -f "/maps/shard-$i.db" ]; then cp "/maps/shard-$i.db" "/work/shard-$i.db"; fi;
              /usr/local/bin/polydep map --substrate pa6 --grid "v=200,300,400;d=10:50:5;rho=2.95:10.95:1"
              --mesh standard --shard "$i/$n" --threads 1 --out "/work/shard-$i.db";
              cp "/work/shard-$i.db" "/maps/shard-$i.db.part";
              mv "/maps/shard-$i.db.part" "/maps/shard-$i.db"
          resources:
            requests: {cpu: "1", memory: 1Gi}
            limits: {memory: 2Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: ["ALL"]}
          volumeMounts:
            - {name: maps, mountPath: /maps}
            - {name: work, mountPath: /work}
      volumes:
        - name: maps
          persistentVolumeClaim: {claimName: polydep-maps}
        - name: work
          emptyDir: {}
