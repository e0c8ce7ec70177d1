# SIFT (OpenCV cv::SIFT with LightGlue's detector settings: contrast threshold 0.0066667, edge
# threshold 10, 4 layers per octave), RootSIFT descriptors, keypoint scale and orientation for
# sift_lightglue. OpenCV detects on a 2x upsampled image: about 0.1 s per 752x480 frame here.
extractor: {}
