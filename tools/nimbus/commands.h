// Command groups of the nimbus tool. Each add*Command registers its subcommands on the app;
// the callbacks throw nimbus::Error on bad input and main() maps that to exit code 1.
#pragma once

#include <nimbus/core/atomic_file.h>
#include <nimbus/core/error.h>
#include <nimbus/core/format.h>
#include <nimbus/core/limits.h>

#include <CLI/CLI.hpp>
#include <glm/vec3.hpp>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace nimbus::tools {

/// `--threads N`: a TBB limit while the returned object lives (none for 0 = all cores).
inline std::unique_ptr<tbb::global_control> threadLimit(int threads) {
    if (threads < 0) throw InvalidArgument("--threads: expected 0 (all cores) or more, got " + std::to_string(threads));
    return threads > 0 ? std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, std::size_t(threads)) : nullptr;
}

/// "1,2.5,-3" → {1, 2.5, −3}; InvalidArgument naming `what` otherwise.
inline std::vector<double> parseNumbers(const std::string& text, const std::string& what) {
    std::vector<double> v;
    std::stringstream ss(text);
    std::string item;
    while (std::getline(ss, item, ',')) {
        char* end = nullptr;
        const double x = std::strtod(item.c_str(), &end);
        if (item.empty() || *end != '\0' || !std::isfinite(x)) throw InvalidArgument(what + ": expected comma-separated numbers, got '" + text + "'");
        v.push_back(x);
    }
    return v;
}

/// "x,y,z" → a point; InvalidArgument naming `what` (the flag) otherwise.
inline glm::dvec3 parsePoint(const std::string& text, const std::string& what) {
    std::vector<double> v;
    try {
        v = parseNumbers(text, what);
    } catch (const InvalidArgument&) {
    }
    if (v.size() != 3) throw InvalidArgument(what + ": expected x,y,z (three finite numbers), got '" + text + "'");
    return {v[0], v[1], v[2]};
}

/// parsePoint, with every coordinate within ±`limit` (kMaxSceneCoordinate for a point handed
/// to Embree or the float capture).
inline glm::dvec3 parsePoint(const std::string& text, const std::string& what, double limit) {
    const glm::dvec3 p = parsePoint(text, what);
    for (int a = 0; a < 3; ++a)
        if (!(std::abs(p[a]) <= limit))
            throw InvalidArgument(what + ": expected coordinates within ±" + formatNumber(limit) + ", got '" + text + "'");
    return p;
}

/// A direction x,y,z of any finite length (not zero), returned unit length. Normalised in
/// double after dividing by the largest component, so 1e300,1e300,0 is (0.707, 0.707, 0)
/// rather than an overflow: the float runtime and the capture only ever see unit vectors.
inline glm::dvec3 normalizeDirection(const glm::dvec3& d, const std::string& what, const std::string& text) {
    const double m = std::max({std::abs(d.x), std::abs(d.y), std::abs(d.z)});
    if (!(m > 0.0) || !std::isfinite(m)) throw InvalidArgument(what + ": expected a non-zero direction x,y,z, got '" + text + "'");
    const glm::dvec3 s = d / m;
    return s / std::sqrt(s.x * s.x + s.y * s.y + s.z * s.z);
}

inline glm::dvec3 parseDirection(const std::string& text, const std::string& what) {
    return normalizeDirection(parsePoint(text, what), what, text);
}

/// A library option's name and the flag that sets it: {"BakeOptions::spacing", "--spacing"}.
using FlagNames = std::vector<std::pair<std::string, std::string>>;

/// Runs `work`; a nimbus::Error it throws is rethrown (same type) with every library option
/// name replaced by its flag, so the user reads the flag they typed. Libraries name their own
/// options; only the command line knows its flags.
template <typename Work>
void withFlagNames(const FlagNames& names, Work&& work) {
    auto rename = [&](std::string m) {
        for (const auto& [field, flag] : names)
            for (std::size_t at = m.find(field); at != std::string::npos; at = m.find(field, at + flag.size())) m.replace(at, field.size(), flag);
        return m;
    };
    try {
        work();
    } catch (const InternalError&) {
        throw;
    } catch (const InvalidArgument& e) {
        throw InvalidArgument(rename(e.what()));
    } catch (const FileError& e) {
        throw FileError(rename(e.what()));
    } catch (const Error& e) {
        throw Error(rename(e.what()));
    }
}

/// `--camera eye_x,eye_y,eye_z,target_x,target_y,target_z[,fov_degrees]`: applies what is
/// given to eye, target and fov (the fov only when given); nothing for an empty text.
inline void parseCamera(const std::string& text, glm::dvec3& eye, glm::dvec3& target, double& fovDegrees) {
    if (text.empty()) return;
    const std::vector<double> c = parseNumbers(text, "--camera");
    if (c.size() != 6 && c.size() != 7) throw InvalidArgument("--camera: expected eye_x,eye_y,eye_z,target_x,target_y,target_z[,fov_degrees]");
    if (c.size() == 7 && !(c[6] > 0.0 && c[6] < 180.0)) throw InvalidArgument("--camera: fov_degrees: expected between 0 and 180");
    eye = {c[0], c[1], c[2]};
    target = {c[3], c[4], c[5]};
    if (c.size() == 7) fovDegrees = c[6];
}

/// `--size WxH` → {W, H}, each 1 to 16384.
inline std::pair<int, int> parseImageSize(const std::string& text) {
    int w = 0, h = 0;
    char x = 0;
    std::stringstream ss(text);
    if (!(ss >> w >> x >> h) || x != 'x' || w < 1 || h < 1 || w > 16384 || h > 16384 || !ss.eof())
        throw InvalidArgument("--size: expected WxH (1 to 16384), got '" + text + "'");
    return {w, h};
}

/// The image of one frame: OUT.EXT itself for a single frame, else OUT_0000.EXT, ….
inline std::string frameName(const std::string& output, int frame, int frames) {
    if (frames == 1) return output;
    const std::filesystem::path p(output);
    char buf[16];
    std::snprintf(buf, sizeof buf, "_%04d", frame);
    return (p.parent_path() / (p.stem().string() + buf + p.extension().string())).string();
}

/// Makes sure `who` can draw: with DISPLAY unset, starts a virtual X server (Xvfb, Mesa
/// llvmpipe) with one WxH screen for the rest of this process and points DISPLAY at it; then
/// opens the display once. Throws nimbus::FileError naming `who` and the reason when Xvfb
/// cannot start or the display cannot be opened. display.cpp.
void ensureDisplay(const std::string& who, int width, int height);

/// `nimbus sh …`: SH projection of environment images.
void addShCommand(CLI::App& app);
/// `nimbus scene …`: validate scenes, probe the light at a point.
void addSceneCommand(CLI::App& app);
/// `nimbus bake`: the probe bake.
void addBakeCommand(CLI::App& app);
/// `nimbus sample`: sample a probe file with the runtime library.
void addSampleCommand(CLI::App& app);
/// `nimbus cloud …`: cloud PRT precompute and render.
void addCloudCommand(CLI::App& app);
/// `nimbus fields …`: occlusion fields of rigid occluders.
void addFieldsCommand(CLI::App& app);
void addPrtCommand(CLI::App& app);
/// `nimbus viz`: offscreen VTK renderings of a probe field.
void addVizCommand(CLI::App& app);
/// `nimbus view`: the interactive GLFW viewer (and its headless screenshot mode).
void addViewCommand(CLI::App& app);

} // namespace nimbus::tools
