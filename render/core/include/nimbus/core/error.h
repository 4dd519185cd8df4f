// nimbus/core/error.h — the exception hierarchy every nimbus library throws.
//
// Three tiers (see docs/conventions.md, "Errors"):
//   * nimbus::Error and its children are thrown for bad files, bad configuration and bad
//     user data. Each message names the file (or argument), the field and what was expected.
//   * NIMBUS_CHECK* abort-free invariant checks throw nimbus::InternalError printing both
//     operands; they guard invariants a caller cannot violate through the public API.
//   * Only main() turns these into exit codes. No nimbus library calls exit() or abort().
//
// Thread-safety: the types are plain values; throwing from several threads is safe.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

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

namespace detail {
template <typename A, typename B>
[[noreturn]] void failCheck(const char* expr, const A& a, const B& b, const char* file,
                            int line) {
    std::ostringstream os;
    os.precision(17);
    os << file << ":" << line << ": check failed: " << expr << " (" << a << " vs " << b << ")";
    throw InternalError(os.str());
}
} // namespace detail

} // namespace nimbus

/// Internal invariant checks that print both operands (pbrt's CHECK_EQ style).
#define NIMBUS_CHECK_OP(a, op, b)                                                          \
    do {                                                                                   \
        const auto& nimbusCheckA_ = (a);                                                   \
        const auto& nimbusCheckB_ = (b);                                                   \
        if (!(nimbusCheckA_ op nimbusCheckB_))                                             \
            ::nimbus::detail::failCheck(#a " " #op " " #b, nimbusCheckA_, nimbusCheckB_,   \
                                        __FILE__, __LINE__);                               \
    } while (false)
#define NIMBUS_CHECK_EQ(a, b) NIMBUS_CHECK_OP(a, ==, b)
#define NIMBUS_CHECK_LE(a, b) NIMBUS_CHECK_OP(a, <=, b)
#define NIMBUS_CHECK_LT(a, b) NIMBUS_CHECK_OP(a, <, b)
