# cmake -DMAP=firmware.map -P no_heap.cmake: fails when the firmware's link map holds an
# allocator (the micro runtime must not need one). Run by ctest after the firmware is built.
if(NOT EXISTS "${MAP}")
  message(FATAL_ERROR "${MAP}: no link map (build lmm_micro_firmware first)")
endif()
file(READ "${MAP}" map)
# Only what was linked: the map's "Linker script and memory map" part, not the archive members
# it merely lists or discarded.
string(FIND "${map}" "Linker script and memory map" start)
string(SUBSTRING "${map}" ${start} -1 linked)
foreach(symbol malloc _malloc_r free _free_r realloc calloc _sbrk _sbrk_r _Znwj _Znaj _ZdlPv)
  if(linked MATCHES "[ \t\n]${symbol}[ \t\n]")
    message(FATAL_ERROR "${MAP}: the firmware links ${symbol}: something in it needs a heap")
  endif()
endforeach()
message(STATUS "${MAP}: no allocator linked")
