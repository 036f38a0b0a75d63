# Event-sensor randomisation ranges for training data (rallies simulate --sensor-ranges): the
# lab's ranges (sim::labSensorRanges) with the shot noise widened to cover both labs (lab A 0.02
# to 0.3 Hz per pixel, lab B, lit at 45 %, 0.15 to 0.9). Keys left out keep the lab's ranges.
shot_noise_hz: [0.02, 0.9]
