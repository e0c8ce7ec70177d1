# Shi-Tomasi corners (OpenCV goodFeaturesToTrack), VINS-Fusion's detector. Its spacing follows
# tracker.min_distance_px; the defaults of extractor.* are VINS-Fusion's.
extractor: {}
