# A zenoh-bridge latency × noise study as a Kubernetes Indexed Job: one shard per completion
# index; the merge is its own Job (study-merge-job.yaml), applied once every shard is done:
#   kubectl apply -f examples/cluster/study-job.yaml
#   kubectl wait --for=condition=complete job/delphin2-study --timeout=24h
#   kubectl apply -f examples/cluster/study-merge-job.yaml
# Every pod mounts the same volume with the repository build (target/release, target/fmu) at
# /work and writes its shard under /work/out/cluster. Pods of one Job land on several nodes, so
# the claim must be ReadWriteMany (NFS, CephFS, a cloud file share; a ReadWriteOnce disk works
# only while every pod is on one node). A pod that is rescheduled resumes its shard from its
# journal (--resume). The runs' own folders are not kept (add --keep-runs for them, ~1 MB a run).
# Each shard cycles its runs through 20 ports; the index moves the base, so pods sharing a
# node (and a network namespace, with hostNetwork) never share a port.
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
              --delay 0,0.1,0.2,0.5,1.0 --jitter 0,0.05,0.1 --loss 0,0.01
              --sigma 0,5e-4,1e-3 --seeds 20
              --port-offset $((20 * JOB_COMPLETION_INDEX))
              --shard "$JOB_COMPLETION_INDEX/8" --resume
              --out "out/cluster/study-shard-$JOB_COMPLETION_INDEX"
          resources: { requests: { cpu: "2" } }
          volumeMounts: [{ name: work, mountPath: /work }]
      volumes:
        - name: work
          persistentVolumeClaim: { claimName: delphin2-work }
