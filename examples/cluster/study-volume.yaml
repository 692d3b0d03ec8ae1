# The volume study-job.yaml and study-merge-job.yaml mount at /work: the repository with its
# build (target/release, target/fmu) and the shards' output. ReadWriteMany, because the shards'
# pods run on several nodes at once; the storage class must offer it (NFS, CephFS, a cloud file
# share). Apply it once, then copy the built repository onto it.
#   kubectl apply -f examples/cluster/study-volume.yaml
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: delphin2-work
spec:
  accessModes: [ReadWriteMany]
  resources: { requests: { storage: 20Gi } }
