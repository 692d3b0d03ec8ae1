# The merge of study-job.yaml's shards, applied only after that Job completed (applied with
# it, it would start at once, fail on the missing shard.json files and exhaust its retries):
#   kubectl wait --for=condition=complete job/delphin2-study --timeout=24h
#   kubectl apply -f examples/cluster/study-merge-job.yaml
# It reads the same ReadWriteMany volume and writes out/cluster/study (study.csv, study.png).
apiVersion: batch/v1
kind: Job
metadata:
  name: delphin2-study-merge
  labels: { step: merge }
spec:
  template:
    spec:
      restartPolicy: OnFailure
      containers:
        - name: merge
          image: debian:bookworm-slim
          workingDir: /work
          command: ["/bin/sh", "-c"]
          args: ["target/release/zenoh-bridge merge out/cluster/study-shard-* --out out/cluster/study"]
          volumeMounts: [{ name: work, mountPath: /work }]
      volumes:
        - name: work
          persistentVolumeClaim: { claimName: delphin2-work }
