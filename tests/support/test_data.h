// Locating third-party test data without committing it: ../shared/data beside the source
// tree (or $NIMBUS_SHARED_DATA), and files that Debian packages install.
#pragma once

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <unistd.h>

namespace nimbus::test {

/// The shared data folder, if present: $NIMBUS_SHARED_DATA, else <source>/../shared/data.
inline std::optional<std::filesystem::path> sharedDataDir() {
    if (const char* env = std::getenv("NIMBUS_SHARED_DATA")) {
        if (std::filesystem::is_directory(env)) return std::filesystem::path(env);
    }
    const std::filesystem::path p = std::filesystem::path(NIMBUS_SOURCE_DIR) / ".." / "shared" / "data";
    if (std::filesystem::is_directory(p)) return std::filesystem::canonical(p);
    return std::nullopt;
}

/// A file under the shared data folder, if it exists.
inline std::optional<std::filesystem::path> sharedData(const std::string& relative) {
    if (auto dir = sharedDataDir()) {
        const auto p = *dir / relative;
        if (std::filesystem::exists(p)) return p;
    }
    return std::nullopt;
}

/// The CC0 lat-long HDR environments: ../shared/data/probes/blender_studiolights, else the
/// same files from Debian's blender-data package (installed by tools/setup-debian.sh).
inline std::vector<std::filesystem::path> studioLightEnvironments() {
    std::vector<std::filesystem::path> dirs;
    if (auto d = sharedData("probes/blender_studiolights")) dirs.push_back(*d);
    dirs.emplace_back("/usr/share/blender/datafiles/studiolights/world");
    for (const auto& dir : dirs) {
        if (!std::filesystem::is_directory(dir)) continue;
        std::vector<std::filesystem::path> files;
        for (const auto& e : std::filesystem::directory_iterator(dir))
            if (e.path().extension() == ".exr") files.push_back(e.path());
        std::sort(files.begin(), files.end());
        if (!files.empty()) return files;
    }
    return {};
}

/// A fresh empty folder for one test's outputs.
inline std::filesystem::path scratchDir(const std::string& name) {
    const auto p = std::filesystem::temp_directory_path() /
                   ("nimbus-test-" + name + "-" + std::to_string(::getpid()));
    std::filesystem::remove_all(p);
    std::filesystem::create_directories(p);
    return p;
}

} // namespace nimbus::test
