// Writing .nprobe files (nimbus/lattice/probe_file_writer.h).
#include <nimbus/lattice/probe_file_writer.h>

#include <nimbus/core/atomic_file.h>
#include <nimbus/core/error.h>

#include <string>
#include <vector>

namespace nimbus::lattice {

void writeProbeFile(const std::filesystem::path& path, const ProbeField& field) {
    const std::vector<std::uint8_t> bytes = serializeProbeFile(field);
    // Never write what readProbeFile would refuse (a value that overflowed float, an origin
    // out of range): the same checks, on the bytes about to be written.
    try {
        (void)parseProbeFile(bytes, path.string());
    } catch (const FileError& e) {
        throw FileError(std::string(e.what()) + " (nothing was written: nimbus does not write a probe file it would not read back)");
    }
    writeBytesAtomically(path, bytes);
}

} // namespace nimbus::lattice
