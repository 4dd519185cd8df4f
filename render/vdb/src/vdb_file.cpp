// OpenVDB files through nimbus's checked writer (nimbus/vdb/vdb_file.h).
#include <nimbus/vdb/vdb_file.h>

#include <nimbus/core/atomic_file.h>
#include <nimbus/core/binary_io.h>
#include <nimbus/core/checksum.h>
#include <nimbus/core/error.h>

#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>

namespace nimbus::vdb {

namespace {

// io::File's own archive writer, pointed at a string stream instead of an unchecked file.
class MemoryArchive : public openvdb::io::File {
public:
    MemoryArchive() : openvdb::io::File("memory.vdb") {}
    std::string serialize(const openvdb::GridCPtrVec& grids, const openvdb::MetaMap& meta) const {
        std::ostringstream os(std::ios_base::out | std::ios_base::binary);
        Archive::write(os, grids, /*seekable=*/true, meta);
        if (!os) throw Error("vdb: the archive could not be serialised");
        return std::move(os).str();
    }
};

// Note [Deterministic file UUID]
// An OpenVDB archive's header carries a random UUID (36 characters after the 21-byte
// magic, version and offsets flag), so two runs wrote different bytes. nimbus stamps one
// derived from the archive's own bytes instead: the same grids give the same file.
void stampUuid(std::vector<std::uint8_t>& bytes) {
    constexpr std::size_t kAt = 21, kLen = 36;
    if (bytes.size() < kAt + kLen || bytes[kAt + 8] != '-' || bytes[kAt + 13] != '-' || bytes[kAt + 18] != '-' || bytes[kAt + 23] != '-')
        throw InternalError("vdb: the archive header does not hold a UUID where OpenVDB 10 writes it");
    for (std::size_t i = 0; i < kLen; ++i) bytes[kAt + i] = '0';
    const std::uint64_t h[2] = {fnv1a64(bytes.data(), bytes.size()), fnv1a64(bytes.data(), bytes.size()) * 0x9e3779b97f4a7c15ull + bytes.size()};
    static const char* kHex = "0123456789abcdef";
    std::size_t digit = 0;
    for (std::size_t i = 0; i < kLen; ++i) {
        if (i == 8 || i == 13 || i == 18 || i == 23) {
            bytes[kAt + i] = '-';
            continue;
        }
        bytes[kAt + i] = std::uint8_t(kHex[(h[digit / 16] >> (4 * (digit % 16))) & 15]);
        ++digit;
    }
}

} // namespace

std::vector<std::uint8_t> serializeVdb(const openvdb::GridCPtrVec& grids, const openvdb::MetaMap& meta) {
    const std::string archive = MemoryArchive().serialize(grids, meta);
    std::vector<std::uint8_t> bytes(archive.begin(), archive.end());
    stampUuid(bytes);
    ByteWriter trailer(std::string_view(kTrailerMagic, 8));
    trailer.put(fnv1a64(bytes.data(), bytes.size()));
    bytes.insert(bytes.end(), trailer.bytes().begin(), trailer.bytes().end());
    return bytes;
}

void writeVdbFile(const std::filesystem::path& path, const openvdb::GridCPtrVec& grids, const openvdb::MetaMap& meta) {
    std::vector<std::uint8_t> bytes;
    try {
        bytes = serializeVdb(grids, meta);
    } catch (const openvdb::Exception& e) {
        throw FileError(path.string() + ": could not be written (" + e.what() + ")");
    }
    writeBytesAtomically(path, bytes);
}

void requireIntactVdb(const std::filesystem::path& path, const std::string& what) {
    const std::string name = path.string();
    requireRegularFile(path, what);
    std::ifstream in(path, std::ios::binary);
    if (!in) throw FileError(name + ": cannot be read (" + what + ")");
    const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (bytes.size() < kTrailerBytes || std::memcmp(bytes.data() + bytes.size() - kTrailerBytes, kTrailerMagic, 8) != 0)
        throw FileError(name + ": expected " + what + " ending in nimbus's 16-byte check trailer; it is cut short, or was not written by nimbus");
    std::uint64_t stored = 0;
    for (int i = 7; i >= 0; --i) stored = (stored << 8) | bytes[bytes.size() - 8 + std::size_t(i)];
    if (stored != fnv1a64(bytes.data(), bytes.size() - kTrailerBytes))
        throw FileError(name + ": checksum: expected the value its trailer records; the file is corrupt");
}

} // namespace nimbus::vdb
