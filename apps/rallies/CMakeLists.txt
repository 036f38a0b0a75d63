file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(rallies ${sources})
target_link_libraries(rallies PRIVATE rallies::core rallies::io rallies::physics rallies::sim
                                      rallies::viz rallies::label rallies::detect rallies::eval CLI11::CLI11 fmt::fmt
                                      nlohmann_json::nlohmann_json OpenCV::imgcodecs OpenCV::core)
target_compile_definitions(rallies PRIVATE RALLIES_VERSION="${PROJECT_VERSION}")
rallies_warnings(rallies)
target_compile_definitions(rallies PRIVATE RALLIES_CONFIG_DIR="${CMAKE_SOURCE_DIR}/configs")
