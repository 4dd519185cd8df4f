// nimbus/viz/probe_viz.h — offscreen VTK renderings of a baked probe field.
//
// Modes (docs/viz.md):
//   Spheres   every probe a small sphere whose vertices are shaded by the probe's own SH
//             irradiance in the vertex normal's direction — a white Lambertian sphere lit by
//             the probe, so its directionality shows; colour bar: the grey scale of the
//             irradiance luminance [W/m²] the exposure maps.
//   Slice     a plane through the lattice (normal along `sliceAxis`, at `sliceAt` or the
//             middle) coloured by the irradiance luminance [W/m²] of a surface facing along
//             the slice normal, sampled through the runtime library (trilinear); colour bar.
//   Gradients an arrow at every probe along ∇ of its irradiance luminance (from the DC
//             gradient), scaled to the spacing and coloured by |∇E| [W/m²/m]; colour bar.
//   Validity  every probe coloured by its state: valid (green), relocated (yellow, with a
//             line to its capture position), filled by dilation (orange), invalid (magenta,
//             the marker colour kInvalidMarker); a categorical colour bar.
//   Levels    every probe of every level (ProbeField::levels) coloured by its level
//             (kLevelColours: level 0 slate, 1 green, 2 yellow, 3 red), its radius scaled with
//             the level's spacing (invalid ones in kInvalidMarker), so where the bake refined
//             shows; a categorical colour bar of the levels' spacings.
//   Error     where the bake is wrong: sample points (VizOptions::errorPoints) as spheres and,
//             when given, a slice of cells (VizOptions::errorSlice) coloured by their relative
//             irradiance error against the reference path tracer, in %, on the ramp of the
//             irradiance modes (colour bar 0 to the points' 95th percentile, at least 10%);
//             slice cells in or touching geometry are dark grey. The caller measures the
//             errors (nimbus viz --mode error: bake::makeErrorPoints, bake::pointErrors).
// In every mode invalid probes are drawn in kInvalidMarker and relocated probes get a line to
// where they were captured; the scene's meshes, when given, are drawn faintly for context.
//
// Rendering needs an X display (Debian's VTK draws through GLX); under a headless machine run
// it inside Xvfb (`nimbus viz` re-runs itself under xvfb-run when DISPLAY is unset). The PNG
// is written atomically.
#pragma once

#include <nimbus/lattice/probe_field.h>
#include <nimbus/scene/scene.h>

#include <glm/vec3.hpp>

#include <array>
#include <filesystem>
#include <optional>
#include <vector>

namespace nimbus::viz {

enum class Mode { Spheres, Slice, Gradients, Validity, Levels, Error };

/// Mode::Error: a point and its relative error (0.1 = 10%).
struct ErrorSample {
    glm::dvec3 position{0.0};
    double error = 0.0;
};
/// Mode::Error: a slice of nu × nv cells, cell (i, j) spanning origin + [i, i+1]·du +
/// [j, j+1]·dv, with the relative error at its centre (row-major in i; NaN: not measured).
struct ErrorSlice {
    int nu = 0, nv = 0;
    glm::dvec3 origin{0.0}, du{0.0}, dv{0.0};
    std::vector<double> error;
};

/// sRGB 8-bit colours of the probe states.
inline constexpr std::array<unsigned char, 3> kInvalidMarker{255, 0, 255};
inline constexpr std::array<unsigned char, 3> kValidColour{40, 200, 60};
inline constexpr std::array<unsigned char, 3> kRelocatedColour{255, 220, 0};
inline constexpr std::array<unsigned char, 3> kFilledColour{255, 130, 0};
/// sRGB 8-bit colours of levels 0 to 3 (Mode::Levels).
inline constexpr std::array<std::array<unsigned char, 3>, 4> kLevelColours{{{110, 120, 150}, {40, 200, 60}, {250, 210, 0}, {230, 40, 40}}};

struct Camera {
    glm::dvec3 eye{0.0}, target{0.0};
    double fovDegrees = 35.0;
};

struct VizOptions {
    Mode mode = Mode::Spheres;
    int width = 960, height = 720;
    std::optional<Camera> camera;      ///< default: the lattice from above a corner
    double probeRadius = 0.0;          ///< [m]; 0 = 0.18 × the spacing
    int sliceAxis = 1;                 ///< 0 x, 1 y, 2 z
    std::optional<double> sliceAt;     ///< [m] along the axis; default the lattice's middle
    double exposure = 0.0;             ///< multiplies E/π before display; 0 = automatic
    const scene::Scene* context = nullptr; ///< meshes drawn faintly (may be null)
    std::vector<ErrorSample> errorPoints;  ///< Mode::Error (at least one)
    ErrorSlice errorSlice;                 ///< Mode::Error, optional (nu = 0: none)
};

struct VizReport {
    int probes = 0, invalid = 0, relocated = 0, filled = 0;
    double exposure = 0.0;       ///< the exposure used
    double maxIrradiance = 0.0;  ///< the colour bar's top [W/m²] (slice, spheres), [W/m²/m] (gradients) or [%] (error)
};

/// Renders `field` to a PNG (atomically). Throws InvalidArgument for bad options (a
/// gradients view of a field baked without gradients names the field) and FileError when the
/// image cannot be written or no display can be opened.
VizReport renderProbeField(const lattice::ProbeField& field, const VizOptions& options, const std::filesystem::path& png);

} // namespace nimbus::viz
