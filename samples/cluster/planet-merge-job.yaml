# The merge of the partitioned build of planet-build-job.yaml (docs/cluster.md):
# apply it once that Job is complete. It checks that every partition is
# done, builds the levels above them and moves the pyramid into place. Run
# again, it finishes an interrupted merge.
apiVersion: batch/v1
kind: Job
metadata:
  name: planet-merge
spec:
  backoffLimit: 3
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: libplanet:latest
          command: ["planet-tile", "merge", "-o", "/data/dem-pyramid", "-j", "4"]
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
