// OpenVDB files through nimbus's checked writer (nimbus/vdb/vdb_file.h).
#include <nimbus/vdb/vdb_file.h>

#include <nimbus/core/binary_io.h>
#include <nimbus/core/error.h>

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

} // namespace

std::vector<std::uint8_t> serializeVdb(const openvdb::GridCPtrVec& grids, const openvdb::MetaMap& meta) {
    const std::string bytes = MemoryArchive().serialize(grids, meta);
    return std::vector<std::uint8_t>(bytes.begin(), bytes.end());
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

} // namespace nimbus::vdb
