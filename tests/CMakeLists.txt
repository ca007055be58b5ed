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
rttloc_test(csv_test core/csv_test.cpp LIBS rttloc::core)
rttloc_test(rtt_walks_import_test core/rtt_walks_import_test.cpp LIBS rttloc::core)
rttloc_test(uji_import_test core/uji_import_test.cpp LIBS rttloc::core)
rttloc_test(multilateration_test core/multilateration_test.cpp LIBS rttloc::core)
rttloc_test(evaluation_test core/evaluation_test.cpp LIBS rttloc::core)
rttloc_test(svg_map_test core/svg_map_test.cpp LIBS rttloc::core)

rttloc_test(grid_map_test core/grid_map_test.cpp LIBS rttloc::core)
rttloc_test(geometry_test core/geometry_test.cpp LIBS rttloc::core)
rttloc_test(rate_vector_test core/rate_vector_test.cpp LIBS rttloc::core)
rttloc_test(grid_posterior_test core/grid_posterior_test.cpp LIBS rttloc::core)
rttloc_test(transition_test core/transition_test.cpp LIBS rttloc::core)
rttloc_test(estimate_test core/estimate_test.cpp LIBS rttloc::core)
rttloc_test(ap_table_test core/ap_table_test.cpp LIBS rttloc::core)
rttloc_test(selector_test core/selector_test.cpp LIBS rttloc::core)
rttloc_test(replay_radio_test core/replay_radio_test.cpp LIBS rttloc::core)
rttloc_test(replay_session_test core/replay_session_test.cpp LIBS rttloc::core)
rttloc_test(pipeline_test core/pipeline_test.cpp LIBS rttloc::core)
rttloc_test(locator_test core/locator_test.cpp LIBS rttloc::core)
rttloc_test(sim_dense_replay_test core/sim_dense_replay_test.cpp LIBS rttloc::core)
rttloc_test(sim_radio_test core/sim_radio_test.cpp LIBS rttloc::core)
rttloc_test(sim_range_model_test core/sim_range_model_test.cpp LIBS rttloc::core)
rttloc_test(sim_scenario_test core/sim_scenario_test.cpp LIBS rttloc::core)
rttloc_test(sim_walker_test core/sim_walker_test.cpp LIBS rttloc::core)
rttloc_test(sim_world_test core/sim_world_test.cpp LIBS rttloc::core)
rttloc_test(nelder_mead_test core/nelder_mead_test.cpp LIBS rttloc::core)
rttloc_test(calibration_test core/calibration_test.cpp LIBS rttloc::core)
rttloc_test(self_calibration_test core/self_calibration_test.cpp LIBS rttloc::core)
rttloc_test(rssi_model_test core/rssi_model_test.cpp LIBS rttloc::core)
rttloc_test(rssi_calibration_test core/rssi_calibration_test.cpp LIBS rttloc::core)
rttloc_test(crossing_loss_test core/crossing_loss_test.cpp LIBS rttloc::core)
rttloc_test(rssi_pipeline_test core/rssi_pipeline_test.cpp LIBS rttloc::core)
rttloc_test(offset_state_test core/offset_state_test.cpp LIBS rttloc::core)
rttloc_test(replay_regression_test core/replay_regression_test.cpp LIBS rttloc::core)
rttloc_test(config_test daemon/config_test.cpp LIBS rttloc_config)

# The offline tool end to end (simulate, evaluate, render, calibrate, import, bad input).
add_test(NAME rttloc_tool_test
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/tools/rttloc_tool_test.py $<TARGET_FILE:rttloc>
          ${PROJECT_SOURCE_DIR}/data)
set_tests_properties(rttloc_tool_test PROPERTIES TIMEOUT 600)

rttloc_test(recording_radio_test core/recording_radio_test.cpp LIBS rttloc::core)
rttloc_test(nl80211_attr_test nl80211/attr_test.cpp LIBS rttloc::nl80211)
rttloc_test(nl80211_codec_test nl80211/codec_test.cpp LIBS rttloc::nl80211)
rttloc_test(nl80211_planner_test nl80211/ftm_planner_test.cpp LIBS rttloc::nl80211)
rttloc_test(nl80211_radio_test nl80211/nl80211_radio_test.cpp LIBS rttloc::nl80211)
rttloc_test(nl80211_range_tool_test nl80211/range_tool_test.cpp LIBS rttloc::nl80211)
add_subdirectory(kernel)  # nl80211-owned: the real-kernel test's guest programs

# core/ must stay pure: no libnl, sd-bus or inih include may appear in it.
add_test(NAME core_is_pure
  COMMAND sh -c "! grep -rnE '#include *[<\"](netlink/|systemd/|ini\\.h|INIReader)' '${PROJECT_SOURCE_DIR}/core'")

# systemd/: the event loop, the bus helpers and the D-Bus service (over a socket pair, no bus daemon).
rttloc_test(event_loop_test systemd/event_loop_test.cpp LIBS rttloc::systemd)
rttloc_test(locator_service_test systemd/locator_service_test.cpp LIBS rttloc::systemd)
rttloc_test(notify_test systemd/notify_test.cpp LIBS rttloc::systemd)

# daemon/: rttlocd's wiring below the bus (backends, published values, georeferencing).
rttloc_test(backend_test daemon/backend_test.cpp LIBS rttloc_daemon)
rttloc_test(georef_test daemon/georef_test.cpp LIBS rttloc_daemon)
rttloc_test(offset_book_test daemon/offset_book_test.cpp LIBS rttloc_daemon)
rttloc_test(snapshot_test daemon/snapshot_test.cpp LIBS rttloc_daemon)
rttloc_test(nmea_test daemon/nmea_test.cpp LIBS rttloc_daemon)
rttloc_test(nmea_feed_test daemon/nmea_feed_test.cpp LIBS rttloc_daemon)
rttloc_test(state_store_test daemon/state_store_test.cpp LIBS rttloc_daemon)

# Fuzz targets (tests/fuzz/README.md). Every build runs each over its committed corpus
# (tests/fuzz/corpus/<target>); with RTTLOC_FUZZ=ON, clang also builds the libFuzzer binaries
# that tests/fuzz/run drives.
function(rttloc_fuzz name)
  cmake_parse_arguments(ARG "" "" "LIBS" ${ARGN})
  add_executable(${name}_corpus fuzz/${name}.cpp fuzz/corpus_main.cpp)
  target_link_libraries(${name}_corpus PRIVATE ${ARG_LIBS} rttloc_flags)
  add_test(NAME ${name}_corpus
           COMMAND ${name}_corpus ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/${name})
  if(RTTLOC_FUZZ)
    add_executable(${name} fuzz/${name}.cpp)
    target_link_libraries(${name} PRIVATE ${ARG_LIBS} rttloc_flags)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  endif()
endfunction()
rttloc_fuzz(csv_fuzz LIBS rttloc::core)
rttloc_fuzz(site_fuzz LIBS rttloc::core)
rttloc_fuzz(offset_state_fuzz LIBS rttloc::core)
rttloc_fuzz(replay_fuzz LIBS rttloc::core)
rttloc_fuzz(config_fuzz LIBS rttloc_config)
# The config corpus starts from the shipped file, every key in it: a key added there must reach it.
add_test(NAME config_fuzz_corpus_has_the_shipped_conf
         COMMAND ${CMAKE_COMMAND} -E compare_files ${PROJECT_SOURCE_DIR}/etc/rttlocd.conf
                 ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/config_fuzz/rttlocd.conf)
rttloc_fuzz(netlink_fuzz LIBS rttloc::nl80211)
add_executable(netlink_seeds fuzz/netlink_seeds.cpp)  # writes corpus/netlink_fuzz
target_link_libraries(netlink_seeds PRIVATE rttloc::nl80211 rttloc_flags)

# Integration tests: the real programs on private dbus-daemons, driven by clients we did not write
# (busctl, gdbus, python3-dbus). The system's python3 is the one with python3-dbus.
find_program(RTTLOC_SYSTEM_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH REQUIRED)
set(RTTLOC_INTEGRATION_ENV
  RTTLOCD=$<TARGET_FILE:rttlocd> RTTLOCCTL=$<TARGET_FILE:rttlocctl> RTTLOC=$<TARGET_FILE:rttloc>
  RTTLOC_SOURCE_DIR=${PROJECT_SOURCE_DIR} RTTLOC_BUILD_DIR=${PROJECT_BINARY_DIR}
  RTTLOC_INSTALL_PREFIX=${CMAKE_INSTALL_PREFIX} RTTLOC_INSTALL_SBINDIR=${CMAKE_INSTALL_FULL_SBINDIR}
  RTTLOC_INSTALL_SYSCONFDIR=${CMAKE_INSTALL_FULL_SYSCONFDIR})
function(rttloc_integration_test name)
  add_test(NAME ${name}
    COMMAND ${RTTLOC_SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/integration/${name}.py)
  set_tests_properties(${name} PROPERTIES ENVIRONMENT "${RTTLOC_INTEGRATION_ENV}" TIMEOUT 300
                                          LABELS integration)
endfunction()
rttloc_integration_test(replay_venue_test)
rttloc_integration_test(restart_test)
rttloc_integration_test(notify_test)
rttloc_integration_test(bad_input_test)
rttloc_integration_test(reload_test)
rttloc_integration_test(install_test)
rttloc_integration_test(api_doc_test)
rttloc_integration_test(demo_test)
rttloc_integration_test(offsets_state_test)
rttloc_integration_test(man_test)
rttloc_integration_test(nmea_feed_test)
rttloc_integration_test(geoclue_test)
rttloc_integration_test(gpsd_test)
