# The real-kernel test's guest programs (tests/kernel/run packs them into the initramfs).
pkg_check_modules(KTEST_LIBNL_GENL REQUIRED IMPORTED_TARGET libnl-genl-3.0)
add_executable(rttloc-kprobe rttloc_kprobe.cpp)
target_link_libraries(rttloc-kprobe PRIVATE rttloc::nl80211 rttloc::core rttloc_flags)
add_executable(hwsim-medium hwsim_medium.cpp)
target_link_libraries(hwsim-medium PRIVATE rttloc::nl80211 rttloc::core PkgConfig::KTEST_LIBNL_GENL rttloc_flags)
# The guest scripts run only inside qemu: check at least that they parse (POSIX sh, as busybox ash;
# the host-side scripts are bash).
add_test(NAME kernel_scripts_parse
  COMMAND sh -c "for f in \"$@\"; do case $f in */run|*/fetch-kernels) bash -n \"$f\" ;; *) sh -n \"$f\" ;; esac || exit 1; done" sh
          ${CMAKE_CURRENT_SOURCE_DIR}/guest-init ${CMAKE_CURRENT_SOURCE_DIR}/guest-lib.sh
          ${CMAKE_CURRENT_SOURCE_DIR}/guest-6.1.sh ${CMAKE_CURRENT_SOURCE_DIR}/guest-6.12.sh
          ${CMAKE_CURRENT_SOURCE_DIR}/run ${CMAKE_CURRENT_SOURCE_DIR}/fetch-kernels)
