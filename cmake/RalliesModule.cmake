# rallies_warnings(target): warnings are errors for project code.
function(rallies_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                                           -Wno-sign-conversion -Werror)
endfunction()

# rallies_module(name DEPS dep...): library rallies_<name> from src/<name>/src/*.cpp with public
# headers in src/<name>/include/rallies/<name>/. Each module links only modules upstream of it.
function(rallies_module name)
  cmake_parse_arguments(ARG "" "" "DEPS;PRIVATE_DEPS" ${ARGN})
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
  add_library(rallies_${name} STATIC ${sources})
  add_library(rallies::${name} ALIAS rallies_${name})
  target_include_directories(rallies_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(rallies_${name} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  rallies_warnings(rallies_${name})
endfunction()

# rallies_test(name [DEPS dep...]): one GoogleTest executable per module from tests/<name>/*.cpp,
# linked with the module rallies::<name> when there is one (tests of the CLI have none).
function(rallies_test module)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/*.cpp)
  add_executable(test_${module} ${sources})
  if(TARGET rallies::${module})
    target_link_libraries(test_${module} PRIVATE rallies::${module})
  endif()
  target_link_libraries(test_${module} PRIVATE ${ARG_DEPS} GTest::gtest_main)
  # Helpers shared by the tests (rallies/test_support/...).
  target_include_directories(test_${module} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
  target_compile_definitions(test_${module} PRIVATE
    RALLIES_SOURCE_DIR="${RALLIES_SOURCE_DIR}" RALLIES_SHARED_DIR="${RALLIES_SHARED_DIR}")
  rallies_warnings(test_${module})
  # Test names carry the module ("core.Camera.Projects") so that `ctest -R core` selects them.
  gtest_discover_tests(test_${module} TEST_PREFIX "${module}." DISCOVERY_TIMEOUT 60)
endfunction()
