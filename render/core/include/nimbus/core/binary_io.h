// nimbus/core/binary_io.h — the one binary encoding every nimbus file format uses: explicit
// little-endian integers and IEEE-754 floats whatever the host, a bounds-checked reader
// whose errors name the file and the section, and a trailing FNV-1a 64 checksum
// (nimbus/core/checksum.h) over everything before it.
//
//     ByteWriter w("NIMBUSAO");           // 8-byte magic
//     w.put(std::uint32_t(1));            // version …
//     w.appendChecksum();
//     writeBytesAtomically(path, w.bytes());   // nimbus/core/atomic_file.h
//
//     const std::vector<std::uint8_t> bytes = readFileBytes(path, "an AO field");
//     ByteReader r(bytes, path.string());
//     r.requireMagic("NIMBUSAO", "an AO field written by nimbus");
//     const auto version = r.get<std::uint32_t>("header");
//
// Supported values: std::uint8_t, std::uint16_t, std::int32_t, std::uint32_t, std::uint64_t, float,
// double.
//
// Standard C++ alone (no POSIX call): the runtime's loader reads through it on any platform;
// writing a file atomically is nimbus/core/atomic_file.h's.
//
// Thread-safety: writers and readers are plain values.
#pragma once

#include <nimbus/core/checksum.h>
#include <nimbus/core/error.h>

#include <algorithm>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace nimbus {

namespace detail {
template <typename T>
inline constexpr bool kBinaryValue = std::is_same_v<T, std::uint8_t> || std::is_same_v<T, std::uint16_t> || std::is_same_v<T, std::int32_t> ||
                                     std::is_same_v<T, std::uint32_t> || std::is_same_v<T, std::uint64_t> ||
                                     std::is_same_v<T, float> || std::is_same_v<T, double>;
template <typename T>
using BinaryBits = std::conditional_t<sizeof(T) == 8, std::uint64_t,
                                      std::conditional_t<sizeof(T) == 4, std::uint32_t, std::conditional_t<sizeof(T) == 2, std::uint16_t, std::uint8_t>>>;
} // namespace detail

class ByteWriter {
public:
    ByteWriter() = default;
    /// Starts with `magic` (its bytes, no terminator).
    explicit ByteWriter(std::string_view magic) : mBytes(magic.begin(), magic.end()) {}

    template <typename T>
    void put(T v) {
        static_assert(detail::kBinaryValue<T>, "ByteWriter::put: not a value of the nimbus binary encoding");
        const auto bits = std::bit_cast<detail::BinaryBits<T>>(v);
        for (std::size_t i = 0; i < sizeof(T); ++i) mBytes.push_back(std::uint8_t(bits >> (8 * i)));
    }
    void putBytes(const void* data, std::size_t n) {
        const auto* p = static_cast<const std::uint8_t*>(data);
        mBytes.insert(mBytes.end(), p, p + n);
    }
    /// Appends the FNV-1a 64 checksum of every byte so far.
    void appendChecksum() { put(fnv1a64(mBytes.data(), mBytes.size())); }

    const std::vector<std::uint8_t>& bytes() const { return mBytes; }
    std::vector<std::uint8_t> take() { return std::move(mBytes); }

private:
    std::vector<std::uint8_t> mBytes;
};

/// Largest input file nimbus reads whole into memory.
inline constexpr std::uintmax_t kMaxInputFileBytes = std::uintmax_t(1) << 34; // 16 GiB

/// Why `path` is not a regular file of at most `maxBytes` (a device such as /dev/zero, a
/// FIFO or a folder would be read forever or not at all), or "" when it is; `what` names the
/// file's kind with its article ("a scene JSON file"). Does not throw (but for bad_alloc).
inline std::string regularFileProblem(const std::filesystem::path& path, const std::string& what,
                                      std::uintmax_t maxBytes = kMaxInputFileBytes) {
    std::error_code ec;
    const auto status = std::filesystem::status(path, ec);
    if (ec || !std::filesystem::exists(status)) return path.string() + ": no such file (cannot open " + what + ")";
    if (!std::filesystem::is_regular_file(status)) return path.string() + ": expected " + what + ", got something else (a folder or a device)";
    const std::uintmax_t size = std::filesystem::file_size(path, ec);
    if (ec || size > maxBytes) return path.string() + ": expected " + what + " of at most " + std::to_string(maxBytes) + " bytes, got " + std::to_string(size);
    return {};
}

/// FileError naming `path` unless it is a regular file of at most `maxBytes` (see
/// regularFileProblem). Returns its size.
inline std::uintmax_t requireRegularFile(const std::filesystem::path& path, const std::string& what,
                                         std::uintmax_t maxBytes = kMaxInputFileBytes) {
    if (std::string problem = regularFileProblem(path, what, maxBytes); !problem.empty()) NIMBUS_THROW(FileError(problem));
    std::error_code ec;
    return std::filesystem::file_size(path, ec);
}

/// The last `n` bytes of a file (fewer when it is shorter; empty when it cannot be read): how
/// writers that do not report failed writes are checked for a finished file's trailer.
inline std::string fileTail(const std::filesystem::path& path, std::size_t n) {
    std::ifstream in(path, std::ios::binary | std::ios::ate);
    if (!in) return {};
    const std::streamoff size = std::streamoff(in.tellg());
    std::string tail(std::size_t(std::min<std::streamoff>(size, std::streamoff(n))), '\0');
    in.seekg(size - std::streamoff(tail.size()));
    in.read(tail.data(), std::streamsize(tail.size()));
    return in ? tail : std::string();
}

/// The 12-byte IEND chunk every finished PNG ends with.
inline constexpr std::string_view kPngTrailer{"\0\0\0\0IEND\xae\x42\x60\x82", 12};

/// The whole file into `out` (a std::vector<std::uint8_t> or nimbus::Array<std::uint8_t>);
/// false with the message in `error` (naming the file and `what` it should be) when it cannot
/// be read. Does not throw (but for bad_alloc).
template <class Bytes>
bool tryReadFileBytes(const std::filesystem::path& path, const std::string& what, Bytes& out, std::string& error) {
    error = regularFileProblem(path, "the " + what + " file");
    if (!error.empty()) return false;
    std::ifstream s(path, std::ios::binary);
    if (!s) {
        error = path.string() + ": cannot open the " + what + " file";
        return false;
    }
    std::error_code ec;
    const std::uintmax_t size = std::filesystem::file_size(path, ec); // checked above: at most kMaxInputFileBytes
    out.resize(std::size_t(size)); // one block, not the doublings of reading to the end
    s.read(reinterpret_cast<char*>(out.data()), std::streamsize(size));
    if (ec || s.gcount() != std::streamsize(size) || s.peek() != std::ifstream::traits_type::eof()) {
        error = path.string() + ": cannot read the " + what + " file (it changed size while being read)";
        return false;
    }
    return true;
}

/// The whole file; FileError naming it (and `what` it should be) when it cannot be opened.
inline std::vector<std::uint8_t> readFileBytes(const std::filesystem::path& path, const std::string& what) {
    std::vector<std::uint8_t> bytes;
    std::string error;
    if (!tryReadFileBytes(path, what, bytes, error)) NIMBUS_THROW(FileError(error));
    return bytes;
}

/// A bounds-checked reader that does not throw: the first failure is kept (error(), naming
/// the file), and from then on need() fails, get() returns zero and floats() reads nothing,
/// so a parser can test ok() after a group of reads, or `return r.fail(…)` at a check.
class CheckedReader {
public:
    /// Reads `bytes` (which must outlive the reader); `name` (the file) starts every message.
    CheckedReader(std::span<const std::uint8_t> bytes, std::string name) : mBytes(bytes), mName(std::move(name)) {}

    /// Keeps "<name>: <what>" unless a failure is already kept; returns false.
    bool fail(const std::string& what) {
        if (mError.empty()) mError = mName + ": " + what;
        return false;
    }
    bool ok() const { return mError.empty(); }
    explicit operator bool() const { return ok(); }
    const std::string& error() const { return mError; }
    const std::string& name() const { return mName; }

    /// Fails with "<section>: truncated …" unless `n` more bytes remain.
    bool need(std::size_t n, const char* section) {
        if (!ok()) return false;
        if (mBytes.size() - mPos < n)
            return fail(std::string(section) + ": truncated (expected " + std::to_string(n) + " more bytes at offset " + std::to_string(mPos) +
                        ", the file has " + std::to_string(mBytes.size()) + ")");
        return true;
    }
    template <typename T>
    T get(const char* section) {
        static_assert(detail::kBinaryValue<T>, "CheckedReader::get: not a value of the nimbus binary encoding");
        if (!need(sizeof(T), section)) return T{};
        detail::BinaryBits<T> bits = 0;
        for (std::size_t i = 0; i < sizeof(T); ++i) bits |= detail::BinaryBits<T>(mBytes[mPos + i]) << (8 * i);
        mPos += sizeof(T);
        return std::bit_cast<T>(bits);
    }
    /// `n` floats into `out` (a std::vector<float> or nimbus::Array<float>), resized to them.
    template <class Floats>
    bool floats(Floats& out, std::size_t n, const char* section) {
        if (n > std::numeric_limits<std::size_t>::max() / 4)
            return fail(std::string(section) + ": truncated (expected " + std::to_string(n) + " floats at offset " + std::to_string(mPos) + ")");
        if (!need(n * 4, section)) return false;
        out.resize(n);
        for (std::size_t i = 0; i < n; ++i) out[i] = get<float>(section);
        return true;
    }

    /// True when the last 8 bytes are the FNV-1a 64 checksum of the rest.
    bool checksumMatches() const {
        if (mBytes.size() < 8) return false;
        std::uint64_t stored = 0;
        for (std::size_t i = 0; i < 8; ++i) stored |= std::uint64_t(mBytes[mBytes.size() - 8 + i]) << (8 * i);
        return fnv1a64(mBytes.data(), mBytes.size() - 8) == stored;
    }

    std::size_t position() const { return mPos; }
    void seek(std::size_t pos) { mPos = pos; }
    std::size_t size() const { return mBytes.size(); }
    std::span<const std::uint8_t> bytes() const { return mBytes; }

private:
    std::span<const std::uint8_t> mBytes;
    std::string mName, mError;
    std::size_t mPos = 0;
};

/// The same reader, throwing FileError (the kept message) at the first failure.
class ByteReader {
public:
    /// Reads `bytes` (which must outlive the reader); `name` (the file) starts every message.
    ByteReader(std::span<const std::uint8_t> bytes, std::string name) : mIn(bytes, std::move(name)) {}

    [[noreturn]] void fail(const std::string& what) const { NIMBUS_THROW(FileError(mIn.name() + ": " + what)); }
    /// FileError "<section>: truncated …" unless `n` more bytes remain.
    void need(std::size_t n, const char* section) {
        if (!mIn.need(n, section)) throwKept();
    }
    /// Checks the 8-byte magic at the start and moves past it.
    void requireMagic(std::string_view magic, const std::string& expected) {
        need(magic.size(), "header");
        if (std::memcmp(mIn.bytes().data(), magic.data(), magic.size()) != 0)
            fail("magic: expected " + std::string(magic.substr(0, magic.find('\0'))) + " (" + expected + ")");
        mIn.seek(magic.size());
    }

    template <typename T>
    T get(const char* section) {
        const T v = mIn.get<T>(section);
        if (!mIn) throwKept();
        return v;
    }
    template <typename T>
    void get(T& v, const char* section = "data") {
        v = get<T>(section);
    }
    template <class Floats>
    void floats(Floats& out, std::size_t n, const char* section) {
        if (!mIn.floats(out, n, section)) throwKept();
    }

    /// True when the last 8 bytes are the FNV-1a 64 checksum of the rest.
    bool checksumMatches() const { return mIn.checksumMatches(); }
    /// FileError unless the file is exactly `want` bytes (for `forWhat`) with a matching checksum.
    void requireSizeAndChecksum(std::size_t want, const std::string& forWhat) const {
        if (size() != want) fail("size: expected " + std::to_string(want) + " bytes for " + forWhat + ", got " + std::to_string(size()));
        if (!checksumMatches()) fail("checksum: mismatch (the file is corrupted or truncated)");
    }

    std::size_t position() const { return mIn.position(); }
    void seek(std::size_t pos) { mIn.seek(pos); }
    std::size_t size() const { return mIn.size(); }
    std::span<const std::uint8_t> bytes() const { return mIn.bytes(); }

private:
    [[noreturn]] void throwKept() const { NIMBUS_THROW(FileError(mIn.error())); }

    CheckedReader mIn;
};

} // namespace nimbus
