# Pictures (PNG plots and drawings). OpenCV stays inside this module's sources.
rallies_module(viz DEPS rallies::core PRIVATE_DEPS OpenCV::imgcodecs OpenCV::imgproc OpenCV::core)
