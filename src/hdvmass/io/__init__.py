"""The edges: files, MLflow and the stages' logic around the pure core."""
