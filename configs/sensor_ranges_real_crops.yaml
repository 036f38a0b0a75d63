# Ranges of the sensor draws for the simulated crops of the real-crop model
# (`rallies train --sim-crops ... --plain-ball --sensor-ranges configs/sensor_ranges_real_crops.yaml`).
# Keys left out keep eval::realCropsCalibration's ranges. With a plain ball (no dotted stencil)
# the calibrated thresholds of 0.4 give 83 active pixels per crop against the real set's 112;
# thresholds around 0.3 give 111 (docs/results.md, "Detector on the real crops").
contrast: [0.22, 0.38]
