/* The WebAssembly module's one source of its own: the module is the C API (lmm/lmm_c.h), exported
 * as it is (wasm/CMakeLists.txt lists the calls), with no main. lmm.mjs reads lmm_transform
 * arrays from the module's memory: the layout it relies on is checked here. */
#include <stddef.h>

#include "lmm/lmm_c.h"

_Static_assert(sizeof(lmm_transform) == 7 * sizeof(float), "lmm.mjs reads lmm_transform as 7 floats");
_Static_assert(offsetof(lmm_transform, position) == 4 * sizeof(float), "lmm.mjs reads the position at float 4");
_Static_assert(sizeof(size_t) == 4 && sizeof(void*) == 4, "lmm.mjs passes sizes and pointers as 32-bit numbers");
