# merge-job.yaml — after polydep-precompute completed: merge every shard into one map database on a local
# disk (idempotent: a point already present is kept; shards from another solver or material version are
# refused), then publish it as /maps/polydep.db for the Deployment's init containers. Run it again after
# adding shards; it only adds what is new.
apiVersion: batch/v1
kind: Job
metadata:
  name: polydep-merge
spec:
  backoffLimit: 2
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
        - name: merge
          image: polydep:latest
          command: ["/bin/sh", "-c"]
          args:
            - set -e;
              if [ -f /maps/polydep.db ]; then cp /maps/polydep.db /work/polydep.db; fi;
              /usr/local/bin/polydep merge /maps/shard-*.db --into /work/polydep.db;
              cp /work/polydep.db /maps/polydep.db.part;
              mv /maps/polydep.db.part /maps/polydep.db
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
