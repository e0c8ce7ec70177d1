# SIFT keypoints (OpenCV, LightGlue's detector settings) tracked by pyramidal Lucas-Kanade. LK
# needs no descriptors, so the RootSIFT descriptors are not computed.
include: ../trackers/lk.yaml
extractor:
  descriptors: false
