# Shared by the Debian cross toolchain files: LMM_TRIPLE names the target.
set(CMAKE_C_COMPILER ${LMM_TRIPLE}-gcc)
set(CMAKE_CXX_COMPILER ${LMM_TRIPLE}-g++)
# The target's libraries live in the cross sysroot (/usr/<triple>) or, for Debian multiarch
# packages such as libbenchmark-dev:<arch>, in /usr/lib/<triple>: search both, never the host's.
set(CMAKE_FIND_ROOT_PATH /usr/${LMM_TRIPLE} /)
set(CMAKE_LIBRARY_ARCHITECTURE ${LMM_TRIPLE})
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)   # flatc runs on the host
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
# qemu-user runs the target's binaries. With Debian's multiarch libc for the target installed
# (./run cross installs it alongside libbenchmark-dev:<arch>), qemu finds the loader in /lib;
# otherwise point it at the cross sysroot. (Seen here: threads hang under qemu 7.2 with the
# older libc6-<arch>-cross sysroot, and run fine with the multiarch libc.)
if(${LMM_TRIPLE} MATCHES "^aarch64")
  set(LMM_QEMU qemu-aarch64)
  set(LMM_TARGET_LOADER /lib/ld-linux-aarch64.so.1)
else()
  set(LMM_QEMU qemu-arm)
  set(LMM_TARGET_LOADER /lib/ld-linux-armhf.so.3)
endif()
if(EXISTS ${LMM_TARGET_LOADER})
  set(CMAKE_CROSSCOMPILING_EMULATOR ${LMM_QEMU})
else()
  set(CMAKE_CROSSCOMPILING_EMULATOR ${LMM_QEMU};-L;/usr/${LMM_TRIPLE})
endif()
