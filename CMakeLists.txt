cmake_minimum_required(VERSION 3.25)
project(rttloc VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(RTTLOC_BUILD_TESTS "Build the unit and integration tests" ON)
option(RTTLOC_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(RTTLOC_WERROR "Treat warnings as errors" OFF)
option(RTTLOC_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(RTTLOC_FUZZ "Also build the libFuzzer targets of tests/fuzz (clang)" OFF)

include(GNUInstallDirs)
find_package(PkgConfig REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
pkg_check_modules(INIH REQUIRED IMPORTED_TARGET inih)

# Warnings and sanitizers apply to our targets only.
add_library(rttloc_flags INTERFACE)
target_compile_options(rttloc_flags INTERFACE -Wall -Wextra -Wshadow -Wnon-virtual-dtor)
if(RTTLOC_WERROR)
  target_compile_options(rttloc_flags INTERFACE -Werror)
endif()
if(RTTLOC_SANITIZE)
  target_compile_options(rttloc_flags INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer
                                                -fno-sanitize-recover=undefined)
  target_link_options(rttloc_flags INTERFACE -fsanitize=address,undefined)
endif()
if(RTTLOC_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "RTTLOC_FUZZ needs clang (libFuzzer)")
  endif()
  target_compile_options(rttloc_flags INTERFACE -fsanitize=fuzzer-no-link)
endif()

# core/: the domain. Pure C++20 + Eigen + nlohmann-json; it cannot see libnl, libsystemd or inih.
add_library(rttloc_core STATIC
  core/ap_table.cpp
  core/band.cpp
  core/calibration.cpp
  core/crossing_loss.cpp
  core/estimate.cpp
  core/evaluation.cpp
  core/file_io.cpp
  core/geometry.cpp
  core/grid_map.cpp
  core/grid_posterior.cpp
  core/import/csv.cpp
  core/import/rtt_walks.cpp
  core/import/uji_rtt_eval.cpp
  core/json_reader.cpp
  core/locator.cpp
  core/mac.cpp
  core/multilateration.cpp
  core/nelder_mead.cpp
  core/observation_model.cpp
  core/obstacle_index.cpp
  core/offset_state.cpp
  core/offsets.cpp
  core/pipeline.cpp
  core/ranging.cpp
  core/recording_radio.cpp
  core/rate_vector.cpp
  core/replay.cpp
  core/replay_radio.cpp
  core/replay_session.cpp
  core/result.cpp
  core/rssi_calibration.cpp
  core/rssi_model.cpp
  core/selector.cpp
  core/self_calibration.cpp
  core/sim/dense_replay.cpp
  core/sim/random_field.cpp
  core/sim/range_model.cpp
  core/sim/range_stats.cpp
  core/sim/rng.cpp
  core/sim/scenario.cpp
  core/sim/sim_radio.cpp
  core/sim/sim_world.cpp
  core/sim/walker.cpp
  core/site.cpp
  core/svg_map.cpp
  core/transition.cpp
)
add_library(rttloc::core ALIAS rttloc_core)
# The grid update's per-cell loop must vectorise: it is most of the time of an epoch. (clang
# vectorises at -O2 already and knows neither GCC flag.)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(core/grid_posterior.cpp PROPERTIES COMPILE_OPTIONS
    "-fno-math-errno;-ftree-loop-vectorize;-fvect-cost-model=dynamic")
else()
  set_source_files_properties(core/grid_posterior.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno")
endif()
target_include_directories(rttloc_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(rttloc_core PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
                                  PRIVATE rttloc_flags)

# nl80211/: the hardware backend. libnl-genl-3 stays private: only core/ types cross its API.
pkg_check_modules(LIBNL_GENL REQUIRED IMPORTED_TARGET libnl-genl-3.0)
add_library(rttloc_nl80211 STATIC
  nl80211/attr.cpp
  nl80211/codec.cpp
  nl80211/ftm_planner.cpp
  nl80211/netlink.cpp
  nl80211/netlink_channel.cpp
  nl80211/nl80211_radio.cpp
  nl80211/range_tool.cpp
)
add_library(rttloc::nl80211 ALIAS rttloc_nl80211)
target_link_libraries(rttloc_nl80211 PUBLIC rttloc::core PRIVATE PkgConfig::LIBNL_GENL rttloc_flags)

# daemon/: the programs and their wiring. The configuration parser is shared by rttlocd and rttloc.
add_library(rttloc_config STATIC daemon/config.cpp)
target_link_libraries(rttloc_config PUBLIC rttloc::core PRIVATE PkgConfig::INIH rttloc_flags)

# Learned offsets per Wi-Fi device, as rttlocd keeps them and rttloc evaluate replays them.
add_library(rttloc_offset_book STATIC daemon/offset_book.cpp)
target_link_libraries(rttloc_offset_book PUBLIC rttloc::core PRIVATE rttloc_flags)

add_executable(rttloc
  daemon/rttloc_calibrate.cpp
  daemon/rttloc_evaluate.cpp
  daemon/rttloc_import.cpp
  daemon/rttloc_main.cpp
  daemon/rttloc_render.cpp
  daemon/rttloc_simulate.cpp
)
target_link_libraries(rttloc PRIVATE rttloc::core rttloc_config rttloc_offset_book CLI11::CLI11
                                     rttloc_flags)
install(TARGETS rttloc RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# systemd/: the sd-event loop, sd_notify and the D-Bus service. Its headers use sd-bus types, so
# libsystemd is public to the programs that link it (core/ still cannot see it).
pkg_check_modules(LIBSYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
add_library(rttloc_systemd STATIC
  systemd/bus.cpp
  systemd/event_loop.cpp
  systemd/locator_service.cpp
  systemd/log.cpp
  systemd/notify.cpp
)
add_library(rttloc::systemd ALIAS rttloc_systemd)
target_link_libraries(rttloc_systemd PUBLIC rttloc::core PkgConfig::LIBSYSTEMD PRIVATE rttloc_flags)

# daemon/: rttlocd's wiring (a library, so tests reach it), rttlocd and rttlocctl.
add_library(rttloc_daemon STATIC
  daemon/backend.cpp
  daemon/daemon.cpp
  daemon/georef.cpp
  daemon/nmea.cpp
  daemon/nmea_feed.cpp
  daemon/snapshot.cpp
  daemon/state_store.cpp
)
target_compile_definitions(rttloc_daemon PRIVATE RTTLOC_VERSION="${PROJECT_VERSION}"
                                                 RTTLOC_SYSCONFDIR="${CMAKE_INSTALL_FULL_SYSCONFDIR}")
target_link_libraries(rttloc_daemon PUBLIC rttloc::core rttloc::systemd rttloc::nl80211
                                           rttloc_config rttloc_offset_book
                                    PRIVATE rttloc_flags)
add_executable(rttlocd daemon/rttlocd.cpp)
target_compile_definitions(rttlocd PRIVATE RTTLOC_VERSION="${PROJECT_VERSION}")
target_link_libraries(rttlocd PRIVATE rttloc_daemon CLI11::CLI11 rttloc_flags)
install(TARGETS rttlocd RUNTIME DESTINATION ${CMAKE_INSTALL_SBINDIR})
add_executable(rttlocctl daemon/rttlocctl.cpp)
target_link_libraries(rttlocctl PRIVATE rttloc::core rttloc::nl80211 rttloc::systemd CLI11::CLI11 rttloc_flags)
install(TARGETS rttlocctl RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# etc/ and the API: where Debian expects them with CMAKE_INSTALL_PREFIX=/usr (the configuration in
# /etc/rttloc, the unit and sysusers file under /usr/lib, the D-Bus policy and activation file
# under /usr/share/dbus-1); `cmake --install` honours DESTDIR.
set(RTTLOC_SYSTEMD_UNIT_DIR "lib/systemd/system" CACHE STRING
    "where rttlocd.service goes (relative to the prefix, or absolute)")
set(RTTLOC_SYSUSERS_DIR "lib/sysusers.d" CACHE STRING
    "where the sysusers.d file for the rttloc user goes (relative to the prefix, or absolute)")
set(RTTLOC_SBINDIR "${CMAKE_INSTALL_FULL_SBINDIR}")
set(RTTLOC_DOCDIR "${CMAKE_INSTALL_FULL_DOCDIR}")
configure_file(etc/rttlocd.service.in ${PROJECT_BINARY_DIR}/etc/rttlocd.service @ONLY)
configure_file(etc/rttlocd-nmea.socket.in ${PROJECT_BINARY_DIR}/etc/rttlocd-nmea.socket @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/etc/rttlocd.service ${PROJECT_BINARY_DIR}/etc/rttlocd-nmea.socket
        DESTINATION ${RTTLOC_SYSTEMD_UNIT_DIR})
install(FILES etc/rttloc.sysusers.conf DESTINATION ${RTTLOC_SYSUSERS_DIR} RENAME rttloc.conf)
install(FILES etc/dbus-1/org.rttloc.Locator1.conf
        DESTINATION ${CMAKE_INSTALL_DATADIR}/dbus-1/system.d)
install(FILES etc/dbus-1/org.rttloc.Locator1.service
        DESTINATION ${CMAKE_INSTALL_DATADIR}/dbus-1/system-services)
install(FILES systemd/org.rttloc.Locator1.xml DESTINATION ${CMAKE_INSTALL_DATADIR}/dbus-1/interfaces)
install(FILES etc/rttlocd.conf DESTINATION ${CMAKE_INSTALL_FULL_SYSCONFDIR}/rttloc)
install(FILES etc/sites/boxstore.site.json DESTINATION ${CMAKE_INSTALL_DATADIR}/rttloc/sites)
install(FILES docs/daemon.md docs/dbus-api.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(FILES docs/man/rttloc.1 docs/man/rttlocctl.1 DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
install(FILES docs/man/rttlocd.conf.5 DESTINATION ${CMAKE_INSTALL_MANDIR}/man5)
install(FILES docs/man/rttlocd.8 DESTINATION ${CMAKE_INSTALL_MANDIR}/man8)

if(RTTLOC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(RTTLOC_BUILD_BENCHMARKS)
  add_subdirectory(tests/bench)
endif()
