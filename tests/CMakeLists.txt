find_package(GTest REQUIRED)
include(GoogleTest)

# rttloc_test(<name> <source> LIBS <targets...>): one test binary per module, linking only what the
# module under test needs, so the linker checks the dependency direction.
function(rttloc_test name source)
  cmake_parse_arguments(ARG "" "" "LIBS" ${ARGN})
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest_main GTest::gmock rttloc_flags)
  target_compile_definitions(${name} PRIVATE
    RTTLOC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    RTTLOC_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

rttloc_test(band_test core/band_test.cpp LIBS rttloc::core)
rttloc_test(mac_test core/mac_test.cpp LIBS rttloc::core)
rttloc_test(site_test core/site_test.cpp LIBS rttloc::core)
rttloc_test(replay_test core/replay_test.cpp LIBS rttloc::core)
rttloc_test(observation_model_test core/observation_model_test.cpp LIBS rttloc::core)
rttloc_test(multilateration_test core/multilateration_test.cpp LIBS rttloc::core)
rttloc_test(evaluation_test core/evaluation_test.cpp LIBS rttloc::core)
rttloc_test(svg_map_test core/svg_map_test.cpp LIBS rttloc::core)

# core/ must stay pure: no libnl, sd-bus or inih include may appear in it.
add_test(NAME core_is_pure
  COMMAND sh -c "! grep -rnE '#include *[<\"](netlink/|systemd/|ini\\.h|INIReader)' '${PROJECT_SOURCE_DIR}/core'")
