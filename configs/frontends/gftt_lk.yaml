# Shi-Tomasi corners tracked by pyramidal Lucas-Kanade (VINS-Fusion's front-end).
include: ../trackers/lk.yaml
