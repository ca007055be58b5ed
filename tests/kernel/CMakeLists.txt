# The real-kernel test's guest programs (tests/kernel/run packs them into the initramfs).
pkg_check_modules(KTEST_LIBNL_GENL REQUIRED IMPORTED_TARGET libnl-genl-3.0)
add_executable(rttloc-kprobe rttloc_kprobe.cpp)
target_link_libraries(rttloc-kprobe PRIVATE rttloc::nl80211 rttloc::core rttloc_flags)
add_executable(hwsim-medium hwsim_medium.cpp)
target_link_libraries(hwsim-medium PRIVATE rttloc::nl80211 rttloc::core PkgConfig::KTEST_LIBNL_GENL rttloc_flags)
