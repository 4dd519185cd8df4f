// Writing .nprt files (nimbus/prt/transfer.h).
#include <nimbus/prt/transfer.h>

#include <nimbus/core/atomic_file.h>
#include <nimbus/core/error.h>

#include <string>
#include <vector>

namespace nimbus::prt {

std::size_t writeTransferFile(const std::filesystem::path& path, const TransferField& field) {
    const std::vector<std::uint8_t> bytes = serializeTransferFile(field);
    // Never write what the reader would refuse: the same checks, on the bytes to be written.
    try {
        (void)parseTransferFile(bytes, path.string());
    } catch (const FileError& e) {
        throw FileError(std::string(e.what()) + " (nothing was written: nimbus does not write a transfer file it would not read back)");
    }
    writeBytesAtomically(path, bytes);
    return bytes.size();
}

} // namespace nimbus::prt
