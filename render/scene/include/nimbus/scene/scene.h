// nimbus/scene/scene.h — the scene model: meshes, materials, lights and an environment.
//
// Units and spaces: metres, SI radiometry (radiance W·sr⁻¹·m⁻², irradiance W·m⁻², intensity
// W·sr⁻¹), world space right-handed with +Y up. Mesh vertices are stored in world space (the
// instance transform already applied). Colours are linear RGB.
//
// Faces: a triangle's front side is the one its vertices wind counter-clockwise around
// (the OBJ/glTF convention); its geometric normal points out of the front. Emissive
// materials emit from the front side only; a ray that meets a back face has found the inside
// of geometry (the bake uses the back-face ratio to find probes stuck in walls).
//
// The JSON format that describes a Scene is documented in docs/scene-format.md and
// scenes/scene.schema.json; loadScene() validates it and names the file, the JSON pointer of
// the field and what was expected in every error.
//
// Thread-safety: a Scene is immutable after loading; all const members may be called from
// many threads at once.
#pragma once

#include <nimbus/image/image.h>
#include <nimbus/scene/medium.h>

#include <glm/mat4x4.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace nimbus::scene {

struct Material {
    std::string name;
    glm::dvec3 albedo{0.0};   ///< diffuse reflectance per channel, each in [0, 1)
    glm::dvec3 emission{0.0}; ///< emitted radiance from the front face [W·sr⁻¹·m⁻²]
    /// Optional albedo texture (linear RGB), multiplied by `albedo`; looked up with the
    /// mesh's texture coordinates, wrapping.
    std::shared_ptr<const image::Image> albedoTexture;
    std::string albedoTexturePath;

    bool emissive() const { return emission.x > 0.0 || emission.y > 0.0 || emission.z > 0.0; }
    /// The albedo at texture coordinates `uv` (wrapping, v up): `albedo` times the texture's
    /// nearest texel, or `albedo` where there is no texture.
    glm::dvec3 albedoAt(const glm::dvec2& uv) const;
};

struct Mesh {
    std::string name;
    std::filesystem::path file;
    glm::dmat4 worldFromObject{1.0};
    std::vector<glm::vec3> positions;       ///< world space
    std::vector<glm::uvec3> triangles;      ///< indices into positions (degenerates removed)
    std::vector<std::uint32_t> materials;   ///< per triangle, index into Scene::materials
    std::vector<glm::vec3> normals;         ///< per vertex, world space, unit; may be empty
    std::vector<glm::vec2> uvs;             ///< per vertex; may be empty
    std::size_t degenerateTrianglesRemoved = 0;
};

enum class LightType { Point, Spot, Directional, Sphere, Rect };

/// Delta lights (point, spot, directional) are invisible to camera and cube-map rays and
/// reach surfaces only by next-event estimation; area lights (sphere, rect) are visible
/// emitters that the ray caster hits like geometry.
struct Light {
    LightType type = LightType::Point;
    std::string name;
    glm::dvec3 position{0.0};   ///< point, spot: [m]
    glm::dvec3 direction{0.0, -1.0, 0.0}; ///< spot axis, directional: the way light travels (unit)
    glm::dvec3 intensity{0.0};  ///< point, spot: [W·sr⁻¹]
    double innerAngle = 0.0;    ///< spot: full intensity inside this half-angle [rad]
    double outerAngle = 0.0;    ///< spot: zero outside this half-angle [rad]
    glm::dvec3 irradiance{0.0}; ///< directional: on a surface facing the light [W·m⁻²]
    double angularRadius = 0.0; ///< directional: half the angular diameter [rad]; 0 = delta
    glm::dvec3 center{0.0};     ///< sphere [m]
    double radius = 0.0;        ///< sphere [m]
    glm::dvec3 radiance{0.0};   ///< sphere, rect [W·sr⁻¹·m⁻²]
    glm::dvec3 corner{0.0}, edgeU{0.0}, edgeV{0.0}; ///< rect: emits towards edgeU × edgeV
    bool twoSided = false;      ///< rect: emit from both sides
    /// point, spot, directional: `"bake": "runtime"` — the probes store this light's
    /// visibility and samplers add its direct light exactly (nimbus/lattice/runtime_light.h);
    /// its bounced light is baked. Default false (`"baked"`): all of it is in the probes' SH.
    bool runtime = false;

    bool isDelta() const { return type == LightType::Point || type == LightType::Spot || type == LightType::Directional; }
    /// Spot falloff in [0, 1] for a unit direction leaving the light (smoothstep in cos).
    double spotFalloff(const glm::dvec3& dirFromLight) const;
};

enum class EnvironmentType { None, Constant, Image, Sky };

/// Radiance arriving from infinitely far away in direction-of-view `dir` (unit, world).
struct Environment {
    EnvironmentType type = EnvironmentType::None;
    glm::dvec3 radiance{0.0};    ///< constant
    std::shared_ptr<const image::Image> image; ///< lat-long radiance (crosses and angular maps are resampled to it on loading)
    std::filesystem::path imagePath;
    double rotation = 0.0;       ///< about +Y [rad], applied to the map (after `flip`)
    bool flip = false;           ///< mirror the map left to right (u → 1 − u), for maps authored mirrored
    double scale = 1.0;          ///< multiplies the map
    // Analytic sky: the CIE standard clear sky (ISO 15469:2004, type 12) luminance
    // distribution, coloured by `zenith` at the zenith; `ground` below the horizon.
    glm::dvec3 sunDirection{0.0, 1.0, 0.0}; ///< towards the sun (unit)
    glm::dvec3 zenith{0.0};
    glm::dvec3 ground{0.0};
    /// `"bake": "layer"`: the probes also store the environment's direct light as a layer of
    /// its own (ProbeField::sky), so that a runtime can change the sky's intensity and colour
    /// without a rebake (docs/bake.md "Sky layer"). Default false (`"baked"`).
    bool layer = false;

    glm::dvec3 eval(const glm::dvec3& dir) const;
    bool isBlack() const;
};

struct Bounds {
    glm::dvec3 lo{1e300}, hi{-1e300};
    void extend(const glm::dvec3& p);
    bool empty() const { return lo.x > hi.x; }
};

class Scene {
public:
    std::filesystem::path path;     ///< the JSON file (for messages); empty for built scenes
    std::vector<Material> materials;
    std::vector<Mesh> meshes;
    std::vector<Light> lights;
    Environment environment;
    std::vector<Bounds> probeVolumes; ///< boxes the probe bake should cover (may be empty)
    /// Participating media (fog), homogeneous in boxes (nimbus/scene/medium.h). The bake
    /// ignores them; the reference path tracer and the fog render do not.
    std::vector<Medium> media;

    Bounds bounds() const;           ///< of meshes and area lights
    std::size_t triangleCount() const;
    /// Throws nimbus::FileError (named after `path`) when nothing can light the scene: no
    /// light, no emissive surface and a black environment.
    void requireSomethingLit() const;
};

/// What loadScene requires of a scene beyond a valid file: `Lit` (the default) that something
/// lights it (Scene::requireSomethingLit), as a bake or a render needs; `Geometry` only its
/// meshes and materials, as an object's precompute (`nimbus prt bake`) needs.
enum class SceneUse { Lit, Geometry };

/// Reads and validates a scene JSON file (docs/scene-format.md). Paths inside it are
/// relative to the file's folder.
Scene loadScene(const std::filesystem::path& file, SceneUse use = SceneUse::Lit);

/// Loads triangles from a mesh file Assimp reads (OBJ, PLY, OFF, glTF 2.0, IFC, …), applies
/// `worldFromObject`, drops degenerate triangles and records the per-triangle material
/// names the file gives (for Scene's material_map). Throws FileError when the file is
/// missing or unreadable or holds no non-degenerate triangle.
struct ImportedMesh {
    Mesh mesh;
    std::vector<std::string> fileMaterialNames; ///< per triangle
};
ImportedMesh importMesh(const std::filesystem::path& file, const glm::dmat4& worldFromObject);

} // namespace nimbus::scene
