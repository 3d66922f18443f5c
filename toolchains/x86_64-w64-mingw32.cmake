# Cross build for 64-bit Windows with Debian's MinGW-w64 GCC (g++-mingw-w64-x86-64-posix); tests
# run under Wine (wine64; ctest uses CMAKE_CROSSCOMPILING_EMULATOR). ./run cross mingw drives it.
set(CMAKE_SYSTEM_NAME Windows)
set(CMAKE_SYSTEM_PROCESSOR x86_64)
set(LMM_TRIPLE x86_64-w64-mingw32)
# The -posix compilers: their libstdc++ has std::thread and std::mutex (the -win32 ones do not).
set(CMAKE_C_COMPILER ${LMM_TRIPLE}-gcc-posix)
set(CMAKE_CXX_COMPILER ${LMM_TRIPLE}-g++-posix)
set(CMAKE_RC_COMPILER ${LMM_TRIPLE}-windres)
# The target's headers and libraries live in the MinGW sysroot: search it, never the host's.
set(CMAKE_FIND_ROOT_PATH /usr/${LMM_TRIPLE})
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)   # flatc runs on the host
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
# The MinGW runtime (libgcc, libstdc++, winpthread) is linked in statically: the .exe files need
# no DLL from the cross compiler's folders, under Wine or on a Windows machine.
set(CMAKE_EXE_LINKER_FLAGS_INIT "-static -static-libgcc -static-libstdc++")
set(CMAKE_SHARED_LINKER_FLAGS_INIT "-static-libgcc -static-libstdc++")
# Wine runs the tests. Debian's wine64 package puts the loader in /usr/lib/wine (the `wine`
# package adds /usr/bin/wine). A prefix of its own in the build folder and no debug channels:
# runs that are quiet and do not depend on ~/.wine. The first start creates the prefix (seconds);
# ./run cross mingw does that once before ctest.
find_program(LMM_WINE NAMES wine64 wine PATHS /usr/lib/wine NO_CMAKE_FIND_ROOT_PATH)
if(NOT LMM_WINE)
  message(FATAL_ERROR "wine64 not found: install wine64 (./run cross mingw installs it)")
endif()
set(LMM_WINEPREFIX ${CMAKE_BINARY_DIR}/wineprefix)
set(CMAKE_CROSSCOMPILING_EMULATOR ${CMAKE_COMMAND};-E;env;WINEPREFIX=${LMM_WINEPREFIX};WINEDEBUG=-all;${LMM_WINE})
