# The learned ball detector: target encoding and decoding, training samples from labelled
# recordings, the YOLOv4-tiny-style network (LibTorch, private: no torch header is public).
find_package(Torch REQUIRED)
rallies_module(detect DEPS rallies::repr rallies::sim rallies::io PRIVATE_DEPS torch yaml-cpp
               OpenCV::dnn OpenCV::core)
