// nimbus/core/error.h — the exception hierarchy every nimbus library throws.
//
// Three tiers (see docs/conventions.md, "Errors"):
//   * nimbus::Error and its children are thrown for bad files, bad configuration and bad
//     user data. Each message names the file (or argument), the field and what was expected.
//   * nimbus::InternalError is thrown for violated internal invariants (a bug in nimbus, not
//     in the caller's data), with the values that broke it in the message.
//   * Only main() turns these into exit codes. No nimbus library calls exit() or abort().
//
// Without exceptions (-fno-exceptions, as engines build; the runtime's closure — core's
// headers, sh, lattice, runtime — compiles so): code throws through NIMBUS_THROW, which then
// prints the message to stderr and calls std::abort(), as the standard library does for its
// own throws. What reaches it there is only misuse (a caller's contract broken: mismatched
// array sizes, an order out of range): bad data — a corrupt or foreign file — takes the
// exception-free paths (lattice::tryParseProbeFile, runtime::ProbeVolume::tryFromBytes and
// the C API), which return the message instead.
//
// Thread-safety: the types are plain values; throwing from several threads is safe.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <stdexcept>
#include <string>

/// 1 when the translation unit is compiled with exceptions (GCC, clang, MSVC spellings).
#if defined(__cpp_exceptions) || defined(__EXCEPTIONS) || defined(_CPPUNWIND)
#define NIMBUS_EXCEPTIONS 1
#else
#define NIMBUS_EXCEPTIONS 0
#endif

/// `throw exception` — or, without exceptions, nimbus::terminateWith(exception) (see above).
#if NIMBUS_EXCEPTIONS
#define NIMBUS_THROW(...) throw __VA_ARGS__
#else
#define NIMBUS_THROW(...) ::nimbus::terminateWith(__VA_ARGS__)
#endif

namespace nimbus {

/// Root of every exception nimbus throws on purpose.
class Error : public std::runtime_error {
public:
    explicit Error(const std::string& what) : std::runtime_error(what) {}
};

/// A caller passed an argument outside the documented domain (an order < 1, a null span,
/// mismatched sizes). Message: "<function>: <argument>: expected …, got …".
class InvalidArgument : public Error {
public:
    using Error::Error;
};

/// A file could not be read or written, or its content is not what its format requires.
/// Message: "<path>: <field or section>: expected …, got …".
class FileError : public Error {
public:
    using Error::Error;
};

/// A violated internal invariant: a bug in nimbus, not in the caller's data.
class InternalError : public Error {
public:
    using Error::Error;
};

/// Without exceptions, where a throw would be: the message on stderr, then std::abort().
[[noreturn]] inline void terminateWith(const std::exception& e) noexcept {
    std::fprintf(stderr, "nimbus: %s\n", e.what());
    std::abort();
}

} // namespace nimbus
