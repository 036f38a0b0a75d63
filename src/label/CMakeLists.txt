# Labelling: frame-camera ball detection, triangulation, segments and fits, 1 kHz event-camera
# labels. OpenCV stays inside this module's sources.
rallies_module(label DEPS rallies::sim rallies::io PRIVATE_DEPS OpenCV::imgproc OpenCV::core)
