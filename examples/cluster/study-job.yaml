# A zenoh-bridge latency × noise study as a Kubernetes Indexed Job: one shard per completion
# index, then a merge Job. Every pod mounts the same volume with the repository build
# (target/release, target/fmu) at /work and writes its shard under /work/out/cluster.
#   kubectl apply -f examples/cluster/study-job.yaml
#   kubectl wait --for=condition=complete job/delphin2-study --timeout=24h
#   kubectl apply -f examples/cluster/study-job.yaml -l step=merge   (or uncomment the merge Job)
# A pod that is rescheduled resumes its shard from its journal (--resume).
apiVersion: batch/v1
kind: Job
metadata:
  name: delphin2-study
  labels: { step: shards }
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimit: 4
  template:
    spec:
      restartPolicy: OnFailure
      containers:
        - name: shard
          image: debian:bookworm-slim
          workingDir: /work
          command: ["/bin/sh", "-c"]
          args:
            - >-
              target/release/zenoh-bridge study --system examples/closed_loop.toml
              --mode realtime --speed 10
              --latency 0,0.1,0.2,0.5,1.0 --jitter 0,0.05,0.1 --loss 0,0.01
              --sigma 0,5e-4,1e-3 --seeds 20
              --shard "$JOB_COMPLETION_INDEX/8" --resume
              --out "out/cluster/study-shard-$JOB_COMPLETION_INDEX"
          resources: { requests: { cpu: "2" } }
          volumeMounts: [{ name: work, mountPath: /work }]
      volumes:
        - name: work
          persistentVolumeClaim: { claimName: delphin2-work }
---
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
