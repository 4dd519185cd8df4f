// nimbus/vdb/vdb_file.h — OpenVDB files written all or nothing.
//
// openvdb::io::File::write streams into a std::ofstream whose errors it never checks, so a
// full disk or a file-size limit left a truncated .vdb in place of a good one. Here the same
// archive (Archive::write, seekable, exactly the bytes io::File writes) is serialised in
// memory and written through nimbus's checked atomic writer (nimbus/core/atomic_file.h):
// every write, the close and the fsync are checked before the rename.
//
// Thread-safety: reentrant; openvdb::initialize() must have been called.
#pragma once

#include <openvdb/openvdb.h>

#include <cstdint>
#include <filesystem>
#include <vector>

namespace nimbus::vdb {

/// The bytes of a .vdb file holding `grids` and the file-level `meta`.
std::vector<std::uint8_t> serializeVdb(const openvdb::GridCPtrVec& grids, const openvdb::MetaMap& meta = openvdb::MetaMap());

/// Writes a .vdb file atomically; FileError naming `path` and the system's reason otherwise.
void writeVdbFile(const std::filesystem::path& path, const openvdb::GridCPtrVec& grids, const openvdb::MetaMap& meta = openvdb::MetaMap());

} // namespace nimbus::vdb
