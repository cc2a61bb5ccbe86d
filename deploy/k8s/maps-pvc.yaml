# maps-pvc.yaml — the shared volume for the shard files and the merged map database. It needs a storage
# class offering ReadWriteMany (NFS, CephFS, a cloud file store). Only whole finished SQLite files are
# copied onto it; nothing opens a database on it while writing (SQLite WAL needs a local disk).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: polydep-maps
spec:
  accessModes: ["ReadWriteMany"]
  resources:
    requests: {storage: 20Gi}
