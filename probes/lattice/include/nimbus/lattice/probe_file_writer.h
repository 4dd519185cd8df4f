// nimbus/lattice/probe_file_writer.h — writing a .nprobe file (docs/probe-format.md).
//
// Apart from nimbus::lattice, which reads: writing atomically takes POSIX calls
// (nimbus/core/atomic_file.h), and the runtime library, which engines build for any platform,
// links the lattice alone. Link nimbus::lattice_writer to write.
#pragma once

#include <nimbus/lattice/probe_field.h>

#include <filesystem>

namespace nimbus::lattice {

/// Writes `field` as a .nprobe file, atomically (temporary file in the same folder, then
/// rename), as the oldest version that holds it; never a file readProbeFile would refuse.
/// Throws nimbus::FileError.
void writeProbeFile(const std::filesystem::path& path, const ProbeField& field);

} // namespace nimbus::lattice
