// LMM_API marks what the library exports; everything else is hidden (the library is built with
// -fvisibility=hidden), so that a shared lmm exposes only its API and a static one can have its
// internals (and its copies of FlatBuffers and xsimd) made local. C and C++.
#ifndef LMM_EXPORT_H
#define LMM_EXPORT_H

#if defined(_WIN32) || defined(__CYGWIN__)
#if defined(LMM_STATIC)  // a static library: nothing to import
#define LMM_API
#elif defined(LMM_BUILDING)  // building lmm.dll
#define LMM_API __declspec(dllexport)
#else  // using lmm.dll
#define LMM_API __declspec(dllimport)
#endif
#elif defined(__GNUC__)
#define LMM_API __attribute__((visibility("default")))
#else
#define LMM_API
#endif

#endif  // LMM_EXPORT_H
