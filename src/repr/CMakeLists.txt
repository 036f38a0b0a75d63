# Event representations for the detector: sliding event windows, surfaces of active events
# (float32 / FP16), crops, binary occupancy.
rallies_module(repr DEPS rallies::core)
