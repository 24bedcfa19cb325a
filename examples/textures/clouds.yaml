# Clouds: white blobs with turbulated edges on a blue sky.
type: clouds
coverage: 0.45
