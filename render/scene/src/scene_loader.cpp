// Reading and validating scene JSON (docs/scene-format.md).
//
// Every error names the file, the JSON pointer of the offending field and what was expected,
// e.g. "level.json: /lights/2/intensity: expected 3 non-negative numbers, got -1". Unknown
// keys are errors, with the nearest valid key suggested.
#include <nimbus/scene/scene.h>

#include <nimbus/core/binary_io.h>
#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/core/format.h>
#include <nimbus/core/json_text.h>
#include <nimbus/core/limits.h>
#include <nimbus/sh/cubemap.h>
#if NIMBUS_SCENE_WITH_VDB
#include <nimbus/vdb/dense_grid.h>
#endif

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/matrix.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdio>
#include <cmath>
#include <fstream>
#include <map>
#include <numbers>
#include <sstream>

namespace nimbus::scene {

namespace {

using json = nlohmann::json;

std::size_t editDistance(const std::string& a, const std::string& b) {
    std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
    for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
    for (std::size_t i = 1; i <= a.size(); ++i) {
        cur[0] = i;
        for (std::size_t j = 1; j <= b.size(); ++j)
            cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
        std::swap(prev, cur);
    }
    return prev[b.size()];
}

std::string shortDump(const json& j) {
    std::string s = j.dump();
    if (s.size() > 60) s = s.substr(0, 57) + "...";
    return s;
}

// Unit01Open: [0, 1); Radiometric: [0, kMaxRadiometricValue] (radiance, intensity, emission).
enum class Range { Any, NonNegative, Positive, Unit01Open, Radiometric };

const char* rangeWords(Range r) {
    switch (r) {
    case Range::Any: return "";
    case Range::NonNegative: return " non-negative";
    case Range::Positive: return " positive";
    case Range::Unit01Open: return "";
    case Range::Radiometric: return " non-negative";
    }
    return "";
}

// What the words of rangeWords leave out: the bound above.
std::string rangeLimit(Range r) {
    return r == Range::Radiometric ? " at most " + formatNumber(kMaxRadiometricValue) + " (nimbus's largest radiometric value)" : "";
}

bool inRange(double v, Range r) {
    switch (r) {
    case Range::Any: return true;
    case Range::NonNegative: return v >= 0.0;
    case Range::Positive: return v > 0.0;
    case Range::Unit01Open: return v >= 0.0 && v < 1.0;
    case Range::Radiometric: return v >= 0.0 && v <= kMaxRadiometricValue;
    }
    return false;
}

class Reader {
public:
    explicit Reader(std::filesystem::path file) : mFile(std::move(file)), mDir(mFile.parent_path()) {}

    [[noreturn]] void fail(const std::string& pointer, const std::string& what) const {
        throw FileError(mFile.string() + ": " + (pointer.empty() ? "/" : pointer) + ": " + what);
    }

    void keys(const json& obj, const std::string& ptr, const std::vector<std::string>& allowed,
              const std::vector<std::string>& required = {}) const {
        if (!obj.is_object()) fail(ptr, "expected an object, got " + shortDump(obj));
        for (const auto& [k, v] : obj.items()) {
            if (std::find(allowed.begin(), allowed.end(), k) != allowed.end()) continue;
            std::string best;
            std::size_t bestD = 1000;
            for (const auto& a : allowed) {
                const std::size_t d = editDistance(k, a);
                if (d < bestD) bestD = d, best = a;
            }
            std::string msg = "unknown key '" + k + "'";
            if (!best.empty() && bestD <= std::max<std::size_t>(2, k.size() / 3)) msg += " (did you mean '" + best + "'?)";
            else {
                msg += "; expected one of:";
                for (const auto& a : allowed) msg += " " + a;
            }
            fail(ptr + "/" + k, msg);
        }
        for (const auto& r : required)
            if (!obj.contains(r)) fail(ptr + "/" + r, "required field is missing");
    }

    double number(const json& j, const std::string& ptr, Range r = Range::Any) const {
        if (!j.is_number()) fail(ptr, std::string("expected a") + rangeWords(r) + " number, got " + shortDump(j));
        const double v = j.get<double>();
        if (!std::isfinite(v)) fail(ptr, "expected a finite number, got " + shortDump(j));
        if (!inRange(v, r)) fail(ptr, std::string("expected a") + rangeWords(r) + " number" + (v > 0.0 ? rangeLimit(r) : "") + ", got " + shortDump(j));
        return v;
    }

    glm::dvec3 vec3(const json& j, const std::string& ptr, Range r = Range::Any, const char* what = "numbers") const {
        const std::string expected = std::string("expected 3") + rangeWords(r) + " " + what;
        if (!j.is_array() || j.size() != 3) fail(ptr, expected + ", got " + shortDump(j));
        glm::dvec3 v;
        for (std::size_t i = 0; i < 3; ++i) {
            if (!j[i].is_number()) fail(ptr, expected + ", got " + shortDump(j[i]));
            v[int(i)] = j[i].get<double>();
            if (!std::isfinite(v[int(i)])) fail(ptr, expected + " (finite), got " + shortDump(j[i]));
            if (!inRange(v[int(i)], r)) fail(ptr, expected + (v[int(i)] > 0.0 ? rangeLimit(r) : "") + ", got " + shortDump(j[i]));
        }
        return v;
    }

    glm::dvec3 direction(const json& j, const std::string& ptr) const {
        const glm::dvec3 d = vec3(j, ptr);
        // Scale by the largest component first: (1e200, 1e200, 0) is a direction too.
        const double m = std::max({std::abs(d.x), std::abs(d.y), std::abs(d.z)});
        if (!(m > 1e-12)) fail(ptr, "expected a non-zero direction, got " + shortDump(j));
        return glm::normalize(d / m);
    }

    /// `min` and `max` of the object `j`, max > min on every axis.
    Bounds box(const json& j, const std::string& ptr) const {
        Bounds b;
        b.lo = vec3(j["min"], ptr + "/min");
        b.hi = vec3(j["max"], ptr + "/max");
        if (!(b.hi.x > b.lo.x && b.hi.y > b.lo.y && b.hi.z > b.lo.z)) fail(ptr + "/max", "expected max > min on every axis");
        return b;
    }

    std::string string(const json& j, const std::string& ptr) const {
        if (!j.is_string()) fail(ptr, "expected a string, got " + shortDump(j));
        return j.get<std::string>();
    }

    std::filesystem::path file(const json& j, const std::string& ptr) const {
        const std::filesystem::path rel = string(j, ptr);
        const std::filesystem::path p = rel.is_absolute() ? rel : mDir / rel;
        std::error_code ec;
        if (!std::filesystem::exists(p, ec)) fail(ptr, "no such file '" + rel.string() + "' (looked for " + p.string() + ")");
        return p;
    }

    glm::dmat4 transform(const json& j, const std::string& ptr) const {
        keys(j, ptr, {"translate", "rotate", "scale", "matrix"});
        glm::dmat4 m(1.0);
        if (j.contains("matrix")) {
            if (j.size() != 1) fail(ptr + "/matrix", "expected 'matrix' alone, not with translate/rotate/scale");
            const json& a = j["matrix"];
            if (!a.is_array() || a.size() != 16) fail(ptr + "/matrix", "expected 16 numbers (row-major 4x4), got " + shortDump(a));
            for (int r = 0; r < 4; ++r)
                for (int c = 0; c < 4; ++c) m[c][r] = number(a[std::size_t(r * 4 + c)], ptr + "/matrix/" + std::to_string(r * 4 + c));
        } else {
            glm::dmat4 t(1.0), rot(1.0), s(1.0);
            if (j.contains("translate")) t = glm::translate(glm::dmat4(1.0), vec3(j["translate"], ptr + "/translate"));
            if (j.contains("rotate")) {
                const json& r = j["rotate"];
                keys(r, ptr + "/rotate", {"axis", "degrees"}, {"axis", "degrees"});
                rot = glm::rotate(glm::dmat4(1.0), number(r["degrees"], ptr + "/rotate/degrees") * kDegrees,
                                  direction(r["axis"], ptr + "/rotate/axis"));
            }
            if (j.contains("scale")) {
                const json& sc = j["scale"];
                const glm::dvec3 v = sc.is_number() ? glm::dvec3(number(sc, ptr + "/scale")) : vec3(sc, ptr + "/scale");
                s = glm::scale(glm::dmat4(1.0), v);
            }
            m = t * rot * s;
        }
        // Invertible relative to its own size: the determinant of the linear part divided by
        // its largest entry (so a scale of 1e300 is judged, not overflowed).
        double norm = 0.0;
        for (int c = 0; c < 3; ++c)
            for (int r = 0; r < 3; ++r) norm = std::max(norm, std::abs(m[c][r]));
        const double relDet = norm > 0.0 ? glm::determinant(glm::dmat3(m) / norm) : 0.0;
        if (!(std::abs(relDet) > 1e-12) || m[0][3] != 0.0 || m[1][3] != 0.0 || m[2][3] != 0.0 || m[3][3] != 1.0)
            fail(ptr, "expected an invertible affine transform, got determinant " + formatNumber(glm::determinant(glm::dmat3(m))));
        return m;
    }

    std::shared_ptr<const image::Image> image(const std::filesystem::path& p, const std::string& ptr) const {
        try {
            return std::make_shared<const image::Image>(image::readImage(p));
        } catch (const FileError& e) {
            fail(ptr, e.what());
        }
    }

private:
    std::filesystem::path mFile, mDir;
};

Material readMaterial(const Reader& rd, const std::string& name, const json& j, const std::string& ptr) {
    rd.keys(j, ptr, {"albedo", "emission", "albedo_texture"});
    Material m;
    m.name = name;
    if (j.contains("albedo")) {
        m.albedo = rd.vec3(j["albedo"], ptr + "/albedo", Range::NonNegative);
        for (int c = 0; c < 3; ++c)
            if (m.albedo[c] >= 1.0)
                rd.fail(ptr + "/albedo", "expected each channel below 1 (radiosity would not converge), got " +
                                             shortDump(j["albedo"]));
    }
    if (j.contains("emission")) m.emission = rd.vec3(j["emission"], ptr + "/emission", Range::Radiometric);
    if (j.contains("albedo_texture")) {
        const auto p = rd.file(j["albedo_texture"], ptr + "/albedo_texture");
        m.albedoTexture = rd.image(p, ptr + "/albedo_texture");
        m.albedoTexturePath = p;
        const glm::dvec3 base = j.contains("albedo") ? m.albedo : glm::dvec3(1.0);
        if (!j.contains("albedo")) m.albedo = glm::dvec3(1.0);
        for (std::size_t i = 0; i < m.albedoTexture->rgb.size(); ++i)
            if (double(m.albedoTexture->rgb[i]) * base[int(i % 3)] >= 1.0 || m.albedoTexture->rgb[i] < 0.0f)
                rd.fail(ptr + "/albedo_texture", "expected texel albedo in [0, 1) (radiosity would not converge), got " +
                                                     formatNumber(m.albedoTexture->rgb[i]) + " at texel " +
                                                     std::to_string(i / 3));
    }
    return m;
}

// A medium's albedo and g, common to every type.
void readScattering(const Reader& rd, const json& j, const std::string& ptr, Medium& m) {
    const json& a = j["albedo"];
    m.albedo = a.is_number() ? glm::dvec3(rd.number(a, ptr + "/albedo")) : rd.vec3(a, ptr + "/albedo");
    for (int c = 0; c < 3; ++c)
        if (!(m.albedo[c] >= 0.0 && m.albedo[c] <= 1.0))
            rd.fail(ptr + "/albedo", "expected a single-scattering albedo in [0, 1] (a number or 3), got " + shortDump(a));
    if (j.contains("g")) {
        m.g = rd.number(j["g"], ptr + "/g");
        if (!(m.g > -1.0 && m.g < 1.0)) rd.fail(ptr + "/g", "expected a Henyey-Greenstein asymmetry in (-1, 1), got " + shortDump(j["g"]));
    }
}

// `"type": "vdb"`: σ_t per voxel = density_scale × the float grid's value, the grid's own
// transform placing it, then the optional `transform` (as a mesh's) placing that in the level
// (vdb::readDenseFloatGrid checks the file; its messages are quoted).
void readVdbMedium(const Reader& rd, const json& j, const std::string& ptr, Medium& m) {
    rd.keys(j, ptr, {"name", "type", "file", "grid", "density_scale", "albedo", "g", "transform"}, {"type", "file", "albedo"});
    if (j.contains("transform")) {
        m.localToWorld = rd.transform(j["transform"], ptr + "/transform");
        m.worldToLocal = glm::inverse(m.localToWorld);
        m.placed = true;
    }
    m.file = rd.file(j["file"], ptr + "/file");
    const std::string gridName = j.contains("grid") ? rd.string(j["grid"], ptr + "/grid") : "density";
    const double scale = j.contains("density_scale") ? rd.number(j["density_scale"], ptr + "/density_scale", Range::NonNegative) : 1.0;
    if (scale > kMaxMediumDensity)
        rd.fail(ptr + "/density_scale", "expected an extinction per unit density of at most " + formatNumber(kMaxMediumDensity) + " per metre, got " +
                                            shortDump(j["density_scale"]));
#if NIMBUS_SCENE_WITH_VDB
    vdb::DenseGrid dense;
    try {
        dense = vdb::readDenseFloatGrid(m.file, gridName, ptr + "/grid", kMaxMediumGridVoxels);
    } catch (const FileError& e) {
        rd.fail(ptr + "/file", e.what());
    }
    auto grid = std::make_shared<MediumGrid>();
    grid->dims = dense.dims;
    grid->voxelSize = dense.voxelSize;
    grid->lo = dense.origin - 0.5 * dense.voxelSize;
    grid->sigma.resize(dense.values.size());
    float largest = 0.0f;
    for (const float v : dense.values) largest = std::max(largest, v);
    if (!(double(largest) * scale <= kMaxMediumDensity))
        rd.fail(ptr + "/density_scale", "the grid's largest density " + formatNumber(largest) + " times " + formatNumber(scale) +
                                            " is an extinction above " + formatNumber(kMaxMediumDensity) + " per metre");
    for (std::size_t i = 0; i < dense.values.size(); ++i) grid->sigma[i] = float(double(dense.values[i]) * scale);
    m.lo = grid->lo;
    m.hi = grid->lo + grid->voxelSize * glm::dvec3(grid->dims);
    m.density = double(largest) * scale;
    m.grid = std::move(grid);
#else
    (void)gridName;
    rd.fail(ptr + "/type", "this nimbus was built without OpenVDB (NIMBUS_WITH_OPENVDB=OFF); expected homogeneous");
#endif
    readScattering(rd, j, ptr, m);
}

Medium readMedium(const Reader& rd, const json& j, const std::string& ptr) {
    if (!j.is_object()) rd.fail(ptr, "expected an object, got " + shortDump(j));
    if (!j.contains("type")) rd.fail(ptr + "/type", "required field is missing (homogeneous or vdb)");
    const std::string type = rd.string(j["type"], ptr + "/type");
    Medium m;
    if (j.contains("name")) m.name = rd.string(j["name"], ptr + "/name");
    if (type == "vdb") {
        readVdbMedium(rd, j, ptr, m);
        return m;
    }
    if (type != "homogeneous") rd.fail(ptr + "/type", "unknown medium type '" + type + "'; expected homogeneous or vdb");
    rd.keys(j, ptr, {"name", "type", "min", "max", "density", "albedo", "g"}, {"type", "min", "max", "density", "albedo"});
    const Bounds box = rd.box(j, ptr);
    m.lo = box.lo;
    m.hi = box.hi;
    m.density = rd.number(j["density"], ptr + "/density", Range::NonNegative);
    if (m.density > kMaxMediumDensity)
        rd.fail(ptr + "/density", "expected an extinction of at most " + formatNumber(kMaxMediumDensity) + " per metre, got " + shortDump(j["density"]));
    readScattering(rd, j, ptr, m);
    return m;
}

Light readLight(const Reader& rd, const json& j, const std::string& ptr) {
    if (!j.is_object()) rd.fail(ptr, "expected an object, got " + shortDump(j));
    if (!j.contains("type")) rd.fail(ptr + "/type", "required field is missing (point, spot, directional, sphere or rect)");
    const std::string type = rd.string(j["type"], ptr + "/type");
    Light l;
    if (j.contains("name")) l.name = rd.string(j["name"], ptr + "/name");
    if (type == "point") {
        rd.keys(j, ptr, {"type", "name", "position", "intensity", "bake"}, {"position", "intensity"});
        l.type = LightType::Point;
        l.position = rd.vec3(j["position"], ptr + "/position");
        l.intensity = rd.vec3(j["intensity"], ptr + "/intensity", Range::Radiometric);
    } else if (type == "spot") {
        rd.keys(j, ptr, {"type", "name", "position", "direction", "intensity", "inner_degrees", "outer_degrees", "bake"},
                {"position", "direction", "intensity", "outer_degrees"});
        l.type = LightType::Spot;
        l.position = rd.vec3(j["position"], ptr + "/position");
        l.direction = rd.direction(j["direction"], ptr + "/direction");
        l.intensity = rd.vec3(j["intensity"], ptr + "/intensity", Range::Radiometric);
        const double outer = rd.number(j["outer_degrees"], ptr + "/outer_degrees", Range::Positive);
        const double inner = j.contains("inner_degrees") ? rd.number(j["inner_degrees"], ptr + "/inner_degrees", Range::NonNegative) : 0.0;
        if (outer > 180.0) rd.fail(ptr + "/outer_degrees", "expected at most 180, got " + shortDump(j["outer_degrees"]));
        if (inner > outer) rd.fail(ptr + "/inner_degrees", "expected at most outer_degrees, got " + shortDump(j["inner_degrees"]));
        l.innerAngle = inner * kDegrees;
        l.outerAngle = outer * kDegrees;
    } else if (type == "directional") {
        rd.keys(j, ptr, {"type", "name", "direction", "irradiance", "angular_diameter_degrees", "bake"}, {"direction", "irradiance"});
        l.type = LightType::Directional;
        l.direction = rd.direction(j["direction"], ptr + "/direction");
        l.irradiance = rd.vec3(j["irradiance"], ptr + "/irradiance", Range::Radiometric);
        if (j.contains("angular_diameter_degrees")) {
            const double d = rd.number(j["angular_diameter_degrees"], ptr + "/angular_diameter_degrees", Range::NonNegative);
            if (d >= 90.0) rd.fail(ptr + "/angular_diameter_degrees", "expected less than 90, got " + shortDump(j["angular_diameter_degrees"]));
            l.angularRadius = 0.5 * d * kDegrees;
        }
    } else if (type == "sphere") {
        rd.keys(j, ptr, {"type", "name", "center", "radius", "radiance", "bake"}, {"center", "radius", "radiance"});
        l.type = LightType::Sphere;
        l.center = rd.vec3(j["center"], ptr + "/center");
        l.radius = rd.number(j["radius"], ptr + "/radius", Range::Positive);
        l.radiance = rd.vec3(j["radiance"], ptr + "/radiance", Range::Radiometric);
    } else if (type == "rect") {
        rd.keys(j, ptr, {"type", "name", "corner", "edge_u", "edge_v", "radiance", "two_sided", "bake"},
                {"corner", "edge_u", "edge_v", "radiance"});
        l.type = LightType::Rect;
        l.corner = rd.vec3(j["corner"], ptr + "/corner");
        l.edgeU = rd.vec3(j["edge_u"], ptr + "/edge_u");
        l.edgeV = rd.vec3(j["edge_v"], ptr + "/edge_v");
        l.radiance = rd.vec3(j["radiance"], ptr + "/radiance", Range::Radiometric);
        if (j.contains("two_sided")) {
            if (!j["two_sided"].is_boolean()) rd.fail(ptr + "/two_sided", "expected true or false, got " + shortDump(j["two_sided"]));
            l.twoSided = j["two_sided"].get<bool>();
        }
        if (!(glm::length(glm::cross(l.edgeU, l.edgeV)) > 1e-12))
            rd.fail(ptr + "/edge_v", "expected edges spanning a non-zero area");
    } else {
        std::string best;
        std::size_t bestD = 100;
        for (const char* t : {"point", "spot", "directional", "sphere", "rect"})
            if (editDistance(type, t) < bestD) bestD = editDistance(type, t), best = t;
        rd.fail(ptr + "/type", "unknown light type '" + type + "'" + (bestD <= 2 ? " (did you mean '" + best + "'?)" : "") +
                                   "; expected point, spot, directional, sphere or rect");
    }
    if (j.contains("bake")) {
        const std::string bake = rd.string(j["bake"], ptr + "/bake");
        if (bake != "baked" && bake != "runtime") rd.fail(ptr + "/bake", "expected \"baked\" or \"runtime\", got " + shortDump(j["bake"]));
        l.runtime = bake == "runtime";
    }
    return l;
}

Environment readEnvironment(const Reader& rd, const json& j, const std::string& ptr) {
    if (!j.is_object()) rd.fail(ptr, "expected an object, got " + shortDump(j));
    if (!j.contains("type")) rd.fail(ptr + "/type", "required field is missing (none, constant, image or sky)");
    const std::string type = rd.string(j["type"], ptr + "/type");
    Environment env;
    if (type == "none") {
        rd.keys(j, ptr, {"type"});
    } else if (type == "constant") {
        rd.keys(j, ptr, {"type", "radiance", "bake"}, {"radiance"});
        env.type = EnvironmentType::Constant;
        env.radiance = rd.vec3(j["radiance"], ptr + "/radiance", Range::Radiometric);
    } else if (type == "image") {
        rd.keys(j, ptr, {"type", "file", "layout", "rotation_degrees", "flip", "scale", "bake"}, {"file"});
        env.type = EnvironmentType::Image;
        env.imagePath = rd.file(j["file"], ptr + "/file");
        auto img = rd.image(env.imagePath, ptr + "/file");
        const std::string layout = j.contains("layout") ? rd.string(j["layout"], ptr + "/layout") : "auto";
        const int w = img->width, h = img->height;
        std::string resolved = layout;
        if (layout == "auto")
            resolved = (w == 2 * h) ? "latlong" : (3 * w == 4 * h || 4 * w == 3 * h) ? "cross" : (6 * w == h) ? "strip" : (w == h) ? "angular" : "unknown";
        const sh::RgbImageView view{w, h, img->rgb};
        if (resolved == "latlong") {
            if (w != 2 * h) rd.fail(ptr + "/file", "expected a 2:1 lat-long image, got " + std::to_string(w) + "x" + std::to_string(h));
            env.image = img;
        } else if (resolved == "cross" || resolved == "strip") {
            sh::CubeMapImage cube;
            if (resolved == "strip") {
                // OpenEXR's cube map: six w×w faces stacked top to bottom in the order +X −X
                // +Y −Y +Z −Z, each oriented as nimbus's faces are (nimbus/sh/cubemap.h),
                // which is nimbus's own face-major layout.
                if (6 * w != h) rd.fail(ptr + "/file", "expected a 1:6 cube strip (OpenEXR's cube map), got " + std::to_string(w) + "x" + std::to_string(h));
                cube = sh::CubeMapImage{w, img->rgb};
            } else {
                const bool horizontal = 3 * w == 4 * h;
                if (!horizontal && 4 * w != 3 * h)
                    rd.fail(ptr + "/file", "expected a 4:3 or 3:4 cube cross, got " + std::to_string(w) + "x" + std::to_string(h));
                cube = sh::cubeFromCross(view, horizontal ? sh::CrossLayout::Horizontal : sh::CrossLayout::Vertical);
            }
            // Convert to lat-long once, so lookups are uniform.
            const int lh = std::max(8, 2 * cube.resolution);
            auto ll = std::make_shared<image::Image>(2 * lh, lh);
            for (int r = 0; r < lh; ++r)
                for (int c = 0; c < 2 * lh; ++c) {
                    const sh::CubeCoord cc = sh::cubeCoord(sh::latLongPixelDirection(c, r, 2 * lh, lh));
                    const int i = std::min(cube.resolution - 1, int(cc.s * cube.resolution));
                    const int jj = std::min(cube.resolution - 1, int(cc.t * cube.resolution));
                    const float* t = cube.rgb.data() + ((std::size_t(cc.face) * std::size_t(cube.resolution) + std::size_t(jj)) * std::size_t(cube.resolution) + std::size_t(i)) * 3;
                    float* d = ll->pixel(c, r);
                    d[0] = t[0], d[1] = t[1], d[2] = t[2];
                }
            env.image = ll;
        } else if (resolved == "angular") {
            if (w != h) rd.fail(ptr + "/file", "expected a square angular map, got " + std::to_string(w) + "x" + std::to_string(h));
            // Debevec's angular map (nimbus/sh/image_view.h): resample to lat-long once, by
            // inverting dir = (u/r sin πr, v/r sin πr, cos πr) at each lat-long pixel.
            const int lh = std::max(8, h / 2);
            auto ll = std::make_shared<image::Image>(2 * lh, lh);
            for (int r = 0; r < lh; ++r)
                for (int c = 0; c < 2 * lh; ++c) {
                    const glm::dvec3 d = sh::latLongPixelDirection(c, r, 2 * lh, lh);
                    const double rad = std::acos(std::clamp(d.z, -1.0, 1.0)) / std::numbers::pi;
                    const double planar = std::sqrt(d.x * d.x + d.y * d.y);
                    const double u = planar > 0.0 ? d.x / planar * rad : 0.0, v = planar > 0.0 ? d.y / planar * rad : 0.0;
                    const int col = std::clamp(int((u + 1.0) * 0.5 * w), 0, w - 1);
                    const int row = std::clamp(int((1.0 - v) * 0.5 * h), 0, h - 1);
                    const float* t = img->pixel(col, row);
                    float* dst = ll->pixel(c, r);
                    dst[0] = t[0], dst[1] = t[1], dst[2] = t[2];
                }
            env.image = ll;
        } else {
            rd.fail(ptr + "/layout", "expected latlong, cross, strip, angular or auto (for a " + std::to_string(w) + "x" + std::to_string(h) +
                                         " image), got '" + layout + "'");
        }
        if (j.contains("rotation_degrees")) env.rotation = rd.number(j["rotation_degrees"], ptr + "/rotation_degrees") * kDegrees;
        if (j.contains("flip")) {
            if (!j["flip"].is_boolean()) rd.fail(ptr + "/flip", "expected true or false, got " + shortDump(j["flip"]));
            env.flip = j["flip"].get<bool>();
        }
        if (j.contains("scale")) env.scale = rd.number(j["scale"], ptr + "/scale", Range::NonNegative);
        // Lossy codecs (DWAA/DWAB) leave tiny negative values around dark pixels: clamp
        // those to zero, but reject real negative data.
        float peak = 0.0f;
        for (float v : env.image->rgb) peak = std::max(peak, v);
        auto clamped = std::make_shared<image::Image>(*env.image);
        for (float& v : clamped->rgb) {
            if (v < -1e-3f * peak) rd.fail(ptr + "/file", "expected non-negative radiance, got " + formatNumber(v));
            v = std::max(v, 0.0f);
        }
        env.image = clamped;
        if (double(peak) * env.scale > kMaxRadiometricValue)
            rd.fail(j.contains("scale") ? ptr + "/scale" : ptr + "/file",
                    "expected the brightest pixel times the scale at most " + formatNumber(kMaxRadiometricValue) +
                        " (nimbus's largest radiometric value), got " + formatNumber(double(peak)) + " x " + formatNumber(env.scale));
    } else if (type == "sky") {
        rd.keys(j, ptr, {"type", "sun_direction", "zenith_radiance", "ground_radiance", "bake"}, {"sun_direction", "zenith_radiance"});
        env.type = EnvironmentType::Sky;
        env.sunDirection = rd.direction(j["sun_direction"], ptr + "/sun_direction");
        env.zenith = rd.vec3(j["zenith_radiance"], ptr + "/zenith_radiance", Range::Radiometric);
        if (j.contains("ground_radiance")) env.ground = rd.vec3(j["ground_radiance"], ptr + "/ground_radiance", Range::Radiometric);
    } else {
        rd.fail(ptr + "/type", "unknown environment type '" + type + "'; expected none, constant, image or sky");
    }
    if (j.contains("bake")) {
        const std::string bake = rd.string(j["bake"], ptr + "/bake");
        if (bake != "baked" && bake != "layer") rd.fail(ptr + "/bake", "expected \"baked\" or \"layer\", got " + shortDump(j["bake"]));
        env.layer = bake == "layer";
    }
    return env;
}

} // namespace

namespace {


// Everything Embree and the float capture see must lie within ±kMaxSceneCoordinate: past
// float range Embree aborts, and near it triangles collapse.
void requireFloatExtent(const Scene& scene, const Reader& rd) {
    const double limit = kMaxSceneCoordinate;
    auto within = [&](const glm::dvec3& p, double pad, const std::string& ptr) {
        const double m = std::max({std::abs(p.x), std::abs(p.y), std::abs(p.z)}) + pad;
        if (!(m <= limit))
            rd.fail(ptr, "expected coordinates within ±" + formatNumber(limit) + " m (float precision), got " + formatNumber(m) + " m");
    };
    for (std::size_t i = 0; i < scene.lights.size(); ++i) {
        const Light& l = scene.lights[i];
        const std::string ptr = "/lights/" + std::to_string(i);
        switch (l.type) {
        case LightType::Point:
        case LightType::Spot: within(l.position, 0.0, ptr + "/position"); break;
        case LightType::Sphere: within(l.center, l.radius, ptr + "/radius"); break;
        case LightType::Rect: within(l.corner, glm::length(l.edgeU) + glm::length(l.edgeV), ptr + "/corner"); break;
        case LightType::Directional: break;
        }
    }
    for (std::size_t i = 0; i < scene.probeVolumes.size(); ++i) {
        within(scene.probeVolumes[i].lo, 0.0, "/probe_volumes/" + std::to_string(i) + "/min");
        within(scene.probeVolumes[i].hi, 0.0, "/probe_volumes/" + std::to_string(i) + "/max");
    }
    for (std::size_t i = 0; i < scene.media.size(); ++i) {
        const Medium& med = scene.media[i];
        const std::string ptr = "/media/" + std::to_string(i);
        if (med.placed) { // its corners in the world, where the transform puts them
            for (int c = 0; c < 8; ++c) within(med.corner(c), 0.0, ptr + "/transform");
            continue;
        }
        const bool grid = med.grid != nullptr; // a grid's bounds come from its file
        within(med.lo, 0.0, ptr + (grid ? "/file" : "/min"));
        within(med.hi, 0.0, ptr + (grid ? "/file" : "/max"));
    }
    // Mesh vertices are checked against the same bound as they are imported (mesh_import.cpp).
}

} // namespace

Scene loadScene(const std::filesystem::path& file, SceneUse use) {
    const std::string name = file.string();
    const std::string text = readJsonText(file, "a scene JSON file");
    json j;
    try {
        j = json::parse(text);
    } catch (const json::parse_error& e) {
        std::string what = e.what();
        const auto pos = what.find("] ");
        throw FileError(name + ": malformed JSON: " + (pos == std::string::npos ? what : what.substr(pos + 2)));
    } catch (const json::out_of_range& e) {
        throw FileError(name + ": malformed JSON: expected finite numbers: " + std::string(e.what()));
    }
    const Reader rd(file);
    rd.keys(j, "", {"format", "version", "materials", "meshes", "lights", "environment", "probe_volumes", "media", "description"});
    if (j.contains("format") && rd.string(j["format"], "/format") != "nimbus-scene")
        rd.fail("/format", "expected \"nimbus-scene\", got " + shortDump(j["format"]));
    if (j.contains("version")) {
        const double v = rd.number(j["version"], "/version");
        if (v != 1.0) rd.fail("/version", "expected 1 (this nimbus reads scene format version 1), got " + shortDump(j["version"]));
    }
    Scene scene;
    scene.path = file;
    std::map<std::string, std::uint32_t> materialIds;
    if (j.contains("materials")) {
        if (!j["materials"].is_object()) rd.fail("/materials", "expected an object of named materials, got " + shortDump(j["materials"]));
        for (const auto& [mname, mj] : j["materials"].items()) {
            materialIds[mname] = std::uint32_t(scene.materials.size());
            scene.materials.push_back(readMaterial(rd, mname, mj, "/materials/" + mname));
        }
    }
    auto materialRef = [&](const json& v, const std::string& ptr) {
        const std::string m = rd.string(v, ptr);
        auto it = materialIds.find(m);
        if (it == materialIds.end()) {
            std::string best;
            std::size_t bestD = 100;
            for (const auto& [k, id] : materialIds)
                if (editDistance(m, k) < bestD) bestD = editDistance(m, k), best = k;
            rd.fail(ptr, "unknown material '" + m + "'" + (bestD <= 2 ? " (did you mean '" + best + "'?)" : ""));
        }
        return it->second;
    };
    if (j.contains("meshes")) {
        if (!j["meshes"].is_array()) rd.fail("/meshes", "expected an array, got " + shortDump(j["meshes"]));
        for (std::size_t i = 0; i < j["meshes"].size(); ++i) {
            const json& mj = j["meshes"][i];
            const std::string ptr = "/meshes/" + std::to_string(i);
            rd.keys(mj, ptr, {"name", "file", "material", "material_map", "exclude_materials", "transform"}, {"file", "material"});
            const std::filesystem::path mf = rd.file(mj["file"], ptr + "/file");
            const glm::dmat4 xf = mj.contains("transform") ? rd.transform(mj["transform"], ptr + "/transform") : glm::dmat4(1.0);
            const std::uint32_t defaultMaterial = materialRef(mj["material"], ptr + "/material");
            std::map<std::string, std::uint32_t> map;
            if (mj.contains("material_map")) {
                if (!mj["material_map"].is_object()) rd.fail(ptr + "/material_map", "expected an object, got " + shortDump(mj["material_map"]));
                for (const auto& [k, v] : mj["material_map"].items()) map[k] = materialRef(v, ptr + "/material_map/" + k);
            }
            ImportedMesh im;
            try {
                im = importMesh(mf, xf);
            } catch (const FileError& e) {
                rd.fail(ptr + "/file", e.what());
            }
            if (mj.contains("exclude_materials")) {
                const json& ex = mj["exclude_materials"];
                if (!ex.is_array()) rd.fail(ptr + "/exclude_materials", "expected an array of material names, got " + shortDump(ex));
                std::vector<std::string> names;
                for (std::size_t e = 0; e < ex.size(); ++e) names.push_back(rd.string(ex[e], ptr + "/exclude_materials/" + std::to_string(e)));
                std::vector<glm::uvec3> kept;
                std::vector<std::string> keptNames;
                for (std::size_t t = 0; t < im.mesh.triangles.size(); ++t)
                    if (std::find(names.begin(), names.end(), im.fileMaterialNames[t]) == names.end()) {
                        kept.push_back(im.mesh.triangles[t]);
                        keptNames.push_back(im.fileMaterialNames[t]);
                    }
                if (kept.empty()) rd.fail(ptr + "/exclude_materials", "expected some triangles to remain, got none");
                im.mesh.triangles = std::move(kept);
                im.fileMaterialNames = std::move(keptNames);
            }
            im.mesh.name = mj.contains("name") ? rd.string(mj["name"], ptr + "/name") : mf.stem().string();
            im.mesh.materials.resize(im.mesh.triangles.size());
            for (std::size_t t = 0; t < im.mesh.triangles.size(); ++t) {
                auto it = map.find(im.fileMaterialNames[t]);
                im.mesh.materials[t] = it == map.end() ? defaultMaterial : it->second;
            }
            scene.meshes.push_back(std::move(im.mesh));
        }
    }
    if (j.contains("lights")) {
        if (!j["lights"].is_array()) rd.fail("/lights", "expected an array, got " + shortDump(j["lights"]));
        for (std::size_t i = 0; i < j["lights"].size(); ++i)
            scene.lights.push_back(readLight(rd, j["lights"][i], "/lights/" + std::to_string(i)));
    }
    if (j.contains("environment")) scene.environment = readEnvironment(rd, j["environment"], "/environment");
    if (j.contains("probe_volumes")) {
        if (!j["probe_volumes"].is_array()) rd.fail("/probe_volumes", "expected an array, got " + shortDump(j["probe_volumes"]));
        for (std::size_t i = 0; i < j["probe_volumes"].size(); ++i) {
            const std::string ptr = "/probe_volumes/" + std::to_string(i);
            const json& v = j["probe_volumes"][i];
            rd.keys(v, ptr, {"min", "max"}, {"min", "max"});
            scene.probeVolumes.push_back(rd.box(v, ptr));
        }
    }
    if (j.contains("media")) {
        if (!j["media"].is_array()) rd.fail("/media", "expected an array, got " + shortDump(j["media"]));
        if (j["media"].size() > kMaxMedia)
            rd.fail("/media", "expected at most " + std::to_string(kMaxMedia) + " media, got " + std::to_string(j["media"].size()));
        for (std::size_t i = 0; i < j["media"].size(); ++i) scene.media.push_back(readMedium(rd, j["media"][i], "/media/" + std::to_string(i)));
    }
    requireFloatExtent(scene, rd);
    if (use == SceneUse::Lit) scene.requireSomethingLit();
    return scene;
}

} // namespace nimbus::scene
