# Event-sensor randomisation ranges for training data (rallies simulate --sensor-ranges): the
# lab's ranges (sim::labSensorRanges) with the shot noise widened to cover both labs (lab A 0.02
# to 0.3 Hz per pixel, lab B, lit at 45 %, 0.15 to 0.9). Keys left out keep the lab's ranges.
# The contrast is the range the shipped detector's lab A data were made with (lab A's default
# was 0.3 to 0.55 then; it is 0.4 to 0.7 now): see configs/sensor_ranges_detector_a.yaml.
contrast: [0.3, 0.55]
shot_noise_hz: [0.02, 0.9]
