// lmm throws nothing across its API; inside, only an allocation failure can throw (std::bad_alloc
// from a container), and the loaders turn it into a Status. Built with -fno-exceptions
// (LMM_NO_EXCEPTIONS) there is nothing to catch: the same code compiles without the handlers, and
// a container that cannot allocate ends the program, as the standard library does in such a build.
#pragma once

#include <cstdlib>
#include <new>

#if defined(LMM_NO_EXCEPTIONS)
#define LMM_TRY if (true)
#define LMM_CATCH_BAD_ALLOC(handler) \
  else {                             \
    handler                          \
  }  // never taken: keeps every path returning
#define LMM_THROW_BAD_ALLOC() std::abort()
#else
#define LMM_TRY try
#define LMM_CATCH_BAD_ALLOC(handler) \
  catch (const std::bad_alloc&) {    \
    handler                          \
  }
#define LMM_THROW_BAD_ALLOC() throw std::bad_alloc()
#endif
