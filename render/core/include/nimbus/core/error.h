// nimbus/core/error.h — the exception hierarchy every nimbus library throws.
//
// Three tiers (see docs/conventions.md, "Errors"):
//   * nimbus::Error and its children are thrown for bad files, bad configuration and bad
//     user data. Each message names the file (or argument), the field and what was expected.
//   * nimbus::InternalError is thrown for violated internal invariants (a bug in nimbus, not
//     in the caller's data), with the values that broke it in the message.
//   * Only main() turns these into exit codes. No nimbus library calls exit() or abort().
//
// Thread-safety: the types are plain values; throwing from several threads is safe.
#pragma once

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

} // namespace nimbus
