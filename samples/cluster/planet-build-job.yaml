# A partitioned planet-tile build as a Kubernetes Indexed Job (docs/cluster.md).
# Pod k (JOB_COMPLETION_INDEX, 0-based) builds partition k + 1 of N into the
# shared output; when the Job is complete, planet-merge-job.yaml finishes it:
#
#   kubectl apply -f planet-build-job.yaml
#   kubectl wait --for=condition=complete job/planet-build --timeout=48h
#   kubectl apply -f planet-merge-job.yaml
#
# N is `completions` and must equal PARTITIONS below. A pod that fails is
# retried on its own index (backoffLimitPerIndex, Kubernetes 1.29 and
# later): the partition resumes where it died. The volume must be one file
# system that every pod mounts read-write (ReadWriteMany: NFS, CephFS, ...).
# Edit the image, the paths and the build options to suit.
apiVersion: batch/v1
kind: Job
metadata:
  name: planet-build
spec:
  completionMode: Indexed
  completions: 16             # N, the partition count
  parallelism: 16             # partitions running at once
  backoffLimitPerIndex: 3     # retries of one partition
  maxFailedIndexes: 0         # any partition out of retries fails the Job
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: partition
          image: libplanet:latest          # an image with planet-tile on the PATH
          env:
            - name: PARTITIONS
              value: "16"                  # = completions
            - name: THREADS
              value: "4"                   # = the CPU request
          command: ["/bin/sh", "-c"]
          args:
            - >-
              exec planet-tile build /data/dem.tif -o /data/dem-pyramid
              --partition "$((JOB_COMPLETION_INDEX + 1))/$PARTITIONS" -j "$THREADS"
          resources:
            requests:
              cpu: "4"
              memory: 4Gi
            limits:
              memory: 4Gi
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: planet-data
