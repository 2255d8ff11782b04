"""Independent routes to the camera's motion, and the one comparison of every path."""
