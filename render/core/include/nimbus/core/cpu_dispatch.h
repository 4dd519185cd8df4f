// nimbus/core/cpu_dispatch.h — NIMBUS_CPU_CLONES: compile a hot function for several x86-64
// levels and let the loader pick the machine's best.
//
// On x86-64 with GCC or clang the function is compiled for AVX-512 (x86-64-v4) and AVX2
// (x86-64-v3) beside the baseline; elsewhere (aarch64, whose NEON the same code targets;
// MSVC) it is compiled once for the target. Not under ThreadSanitizer: the clones' resolver
// runs while the loader relocates, before TSan's runtime exists, and its instrumentation
// crashes there. For source files only: public headers stay free of compiler extensions.
#pragma once

#if defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define NIMBUS_THREAD_SANITIZER 1
#endif
#endif
#if defined(__SANITIZE_THREAD__)
#define NIMBUS_THREAD_SANITIZER 1
#endif

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__)) && !defined(NIMBUS_THREAD_SANITIZER)
#define NIMBUS_CPU_CLONES __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define NIMBUS_CPU_CLONES
#endif
