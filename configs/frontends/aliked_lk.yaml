# ALIKED tracked by LK: variant aliked-t16, the fastest (LK needs no descriptors;
# --set extractor.model=aliked-n16 for the official default).
extractor:
  model: aliked-t16
