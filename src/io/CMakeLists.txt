rallies_module(io DEPS rallies::core PRIVATE_DEPS fmt::fmt HDF5::HDF5 ZLIB::ZLIB)
