"""RGB-D following (seed 001 §2.2): camera model, elliptical-mask depth, pseudo-laser obstacles, visual tracker,
keypoint check and re-identification, plugged into the same supervisor as the lidar path.

OpenCV and onnxruntime come with the ``pomona[rgbd]`` extra and are imported lazily.
"""
