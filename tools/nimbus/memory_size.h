// memory_size.h — the --max-memory flag that bake and cloud precompute share.
#pragma once

#include <nimbus/core/error.h>

#include <unistd.h>

#include <cctype>
#include <cstdint>
#include <cstdlib>
#include <string>

namespace nimbus::tools {

// The default --max-memory: three quarters of this machine's physical memory.
inline std::uint64_t defaultMaxMemory() {
    const long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGESIZE);
    return pages > 0 && page > 0 ? std::uint64_t(pages) / 4 * 3 * std::uint64_t(page) : 0;
}

// `--max-memory SIZE`: 1 MiB to 1 EiB.
inline std::uint64_t parseSize(const std::string& text) {
    if (text.empty()) return defaultMaxMemory();
    char* end = nullptr;
    const double v = std::strtod(text.c_str(), &end);
    std::string unit(end);
    for (auto& c : unit) c = char(std::toupper(static_cast<unsigned char>(c)));
    double mul = 1.0;
    if (unit == "" || unit == "B") mul = 1.0;
    else if (unit == "K" || unit == "KB" || unit == "KIB") mul = 1024.0;
    else if (unit == "M" || unit == "MB" || unit == "MIB") mul = 1024.0 * 1024.0;
    else if (unit == "G" || unit == "GB" || unit == "GIB") mul = 1024.0 * 1024.0 * 1024.0;
    else throw InvalidArgument("--max-memory: expected a size such as 512M or 8G, got '" + text + "'");
    const double bytes = v * mul;
    if (!(bytes >= 1024.0 * 1024.0 && bytes <= 0x1p60))
        throw InvalidArgument("--max-memory: expected a size from 1M to 1073741824G, got '" + text + "'");
    return std::uint64_t(bytes);
}

} // namespace nimbus::tools
