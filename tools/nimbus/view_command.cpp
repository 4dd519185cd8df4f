// `nimbus view SCENE [--probes FILE.nprobe] [--cloud FILE.vdb] [--object-at x,y,z]
//      [--prt OBJECT.nprt]… [--prt-scale S] [--gizmos] [--camera …] [--size WxH]
//      [--screenshot IMAGE.png [--frames N]] [--json]`
// The interactive viewer (GLFW + OpenGL 2.1): the scene shaded by the probes (the runtime
// library at every vertex, as an engine's lightmap-free path would), a dynamic sphere moved
// through the level, lit by the runtime library every frame and darkening the scene around it
// through its ambient-occlusion field (nimbus::fields), probe gizmos, and the relit
// cloud with its light dragged by the mouse, and the scene's fog (its media) lit by the probes
// through a froxel grid as the camera moves (docs/fog.md); the frame time on screen. docs/viz.md.
//
// With --prt the dynamic object is a PRT object (nimbus prt bake; one file per transfer kind,
// e.g. its unshadowed, shadowed and interreflected transfers), lit every frame by the probes
// through its transfer (nimbus::prt_runtime); T cycles through the files and plain probe
// shading (the window's title says which).
//
// Keys: W/A/S/D and Q/E move the object; T cycles its shading; G toggles the probe gizmos; Esc
// quits. Mouse: left drag moves the cloud's light, right drag orbits the camera, the wheel zooms.
// With --screenshot the window is hidden, N frames are drawn and the last one is written as a
// PNG (under its own Xvfb when there is no display: display.cpp).
#include "commands.h"
#include "fog_render.h"

#include <nimbus/cloud/render.h>
#include <nimbus/cloud/transfer.h>
#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/core/frame.h>
#include <nimbus/fields/ao_field.h>
#include <nimbus/fields/shapes.h>
#include <nimbus/core/binary_io.h>
#include <nimbus/image/image.h>
#include <nimbus/prt/probe_lighting.h>
#include <nimbus/runtime/probe_volume.h>
#include <nimbus/scene/ray_tracer.h>
#include <nimbus/scene/scene.h>
#include <nimbus/sh/rotation.h>

#include <GLFW/glfw3.h>
#include <tbb/parallel_for.h>
#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace nimbus::tools {

namespace {


struct ViewArgs {
    std::string scene, probes, cloud, screenshot, objectAt, camera, size = "960x640";
    std::vector<std::string> prt;
    double prtScale = 0.0;
    int frames = 1;
    bool gizmos = false, json = false;
};

float srgb(double linear) { return image::linearToSrgb(float(std::clamp(linear, 0.0, 1.0))); }

// Vertex arrays for glDrawArrays(GL_TRIANGLES / GL_POINTS).
struct Batch {
    std::vector<float> xyz, rgba;
    void add(const glm::dvec3& p, const glm::dvec3& c, double a = 1.0) {
        xyz.insert(xyz.end(), {float(p.x), float(p.y), float(p.z)});
        rgba.insert(rgba.end(), {srgb(c.x), srgb(c.y), srgb(c.z), float(a)});
    }
    void draw(GLenum mode) const {
        if (xyz.empty()) return;
        glEnableClientState(GL_VERTEX_ARRAY);
        glEnableClientState(GL_COLOR_ARRAY);
        glVertexPointer(3, GL_FLOAT, 0, xyz.data());
        glColorPointer(4, GL_FLOAT, 0, rgba.data());
        glDrawArrays(mode, 0, GLsizei(xyz.size() / 3));
        glDisableClientState(GL_COLOR_ARRAY);
        glDisableClientState(GL_VERTEX_ARRAY);
    }
};

// A 5 × 7 bitmap font for the frame-time readout (digits, '.', ' ', and the letters used).
const std::array<unsigned char, 7>* glyph(char c) {
    static const std::array<unsigned char, 7> digits[10] = {
        {14, 17, 19, 21, 25, 17, 14}, {4, 12, 4, 4, 4, 4, 14},    {14, 17, 1, 2, 4, 8, 31},  {31, 2, 4, 2, 1, 17, 14},
        {2, 6, 10, 18, 31, 2, 2},     {31, 16, 30, 1, 1, 17, 14}, {6, 8, 16, 30, 17, 17, 14}, {31, 1, 2, 4, 8, 8, 8},
        {14, 17, 17, 14, 17, 17, 14}, {14, 17, 17, 15, 1, 2, 12}};
    static const std::array<unsigned char, 7> dot{0, 0, 0, 0, 0, 12, 12}, m{0, 0, 26, 21, 21, 17, 17}, s{0, 0, 14, 16, 14, 1, 30},
        f{6, 9, 8, 28, 8, 8, 8}, r{0, 0, 22, 25, 16, 16, 16}, a{0, 0, 14, 1, 15, 17, 15}, e{0, 0, 14, 17, 31, 16, 14};
    if (c >= '0' && c <= '9') return &digits[c - '0'];
    switch (c) {
    case '.': return &dot;
    case 'm': return &m;
    case 's': return &s;
    case 'f': return &f;
    case 'r': return &r;
    case 'a': return &a;
    case 'e': return &e;
    default: return nullptr;
    }
}

// Text in window pixels from the top-left corner, `scale` pixels per font pixel.
void drawText(const std::string& text, int x, int y, int scale, int width, int height) {
    glMatrixMode(GL_PROJECTION);
    glPushMatrix();
    glLoadIdentity();
    glOrtho(0, width, height, 0, -1, 1);
    glMatrixMode(GL_MODELVIEW);
    glPushMatrix();
    glLoadIdentity();
    glDisable(GL_DEPTH_TEST);
    glColor3f(1.0f, 1.0f, 0.6f);
    glBegin(GL_QUADS);
    for (std::size_t k = 0; k < text.size(); ++k) {
        const auto* g = glyph(text[k]);
        if (!g) continue;
        for (int row = 0; row < 7; ++row)
            for (int col = 0; col < 5; ++col) {
                if (!((*g)[std::size_t(row)] & (16 >> col))) continue;
                const float px = float(x + (int(k) * 6 + col) * scale), py = float(y + row * scale);
                glVertex2f(px, py);
                glVertex2f(px + float(scale), py);
                glVertex2f(px + float(scale), py + float(scale));
                glVertex2f(px, py + float(scale));
            }
    }
    glEnd();
    glEnable(GL_DEPTH_TEST);
    glPopMatrix();
    glMatrixMode(GL_PROJECTION);
    glPopMatrix();
    glMatrixMode(GL_MODELVIEW);
}

void lookAt(const glm::dvec3& eye, const glm::dvec3& target, double fovDegrees, double aspect, double nearZ, double farZ) {
    glMatrixMode(GL_PROJECTION);
    glLoadIdentity();
    const double t = nearZ * std::tan(0.5 * fovDegrees * kPi / 180.0);
    glFrustum(-t * aspect, t * aspect, -t, t, nearZ, farZ);
    glMatrixMode(GL_MODELVIEW);
    glLoadIdentity();
    const ViewFrame view = nimbus::lookAt(eye, target, "--camera");
    const glm::dvec3 f = view.forward, s = view.right, u = view.up;
    const double m[16] = {s.x, u.x, -f.x, 0, s.y, u.y, -f.y, 0, s.z, u.z, -f.z, 0, 0, 0, 0, 1};
    glMultMatrixd(m);
    glTranslated(-eye.x, -eye.y, -eye.z);
}

double luminance(const glm::dvec3& c) { return 0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z; }

struct Viewer {
    const ViewArgs& args;
    int width, height;
    scene::Scene sc;
    std::optional<runtime::ProbeVolume> probes;
    std::optional<cloud::TransferField> cloudField;
    Batch sceneTris, gizmoPoints, cloudPoints;
    // The scene's vertices and their unoccluded display colours, for the object's AO.
    std::vector<glm::dvec3> scenePos, sceneNormal, sceneColour;
    std::vector<char> darkened; // recoloured by the object's AO last frame
    // The scene's fog (its media, lit by the probes through a froxel grid: docs/fog.md), at every
    // vertex: the fog's radiance in front of it (display units) and its transmittance; recomputed
    // when the camera moves.
    std::vector<glm::dvec3> fogAdd;
    std::vector<double> fogT;
    std::optional<FogFroxels> fogGrid;
    std::unique_ptr<scene::RayTracer> tracer; // how far the probes' light crosses the fog
    std::optional<FogCamera> fogCamera;
    glm::dvec3 fogEye{0.0}, fogTarget{0.0};
    double fogMs = 0.0;
    fields::AoField objectAo; // the dynamic sphere's ambient-occlusion field (Kontkanen & Laine)
    std::vector<std::size_t> cloudVoxels;
    std::vector<float> cloudRadiance;
    scene::Mesh object;      // unit icosphere, or a PRT object's mesh in its own frame
    double objectRadius = 0.1;
    // PRT objects (--prt): one transfer a file, the same mesh; `prtShown` == their count is plain
    // probe shading.
    struct PrtObject {
        std::string file;
        prt::TransferField field;
        prt::PackedTransfer packed;
    };
    std::vector<PrtObject> prtObjects;
    std::size_t prtShown = 0;
    double prtScale = 1.0;
    glm::dvec3 prtCentre{0.0};
    std::vector<glm::vec3> prtRadiance;
    glm::dvec3 objectAt{0.0}, objectMean{0.0};
    double exposure = 1.0;
    glm::dvec3 lo{1e300}, hi{-1e300};
    double lightAzimuth = 0.6, lightElevation = 0.7;
    bool lightChanged = true, showGizmos;
    // Camera orbit.
    glm::dvec3 target{0.0};
    double yaw = 0.8, pitch = 0.45, distance = 5.0, fov = 50.0;
    std::optional<glm::dvec3> fixedEye;

    explicit Viewer(const ViewArgs& a, int w, int h) : args(a), width(w), height(h), showGizmos(a.gizmos) {
        sc = scene::loadScene(a.scene);
        if (!a.probes.empty()) probes.emplace(runtime::ProbeVolume::load(a.probes));
        if (!a.cloud.empty()) cloudField.emplace(cloud::readTransfer(a.cloud));
        const scene::Bounds b = sc.bounds();
        if (!b.empty()) {
            lo = b.lo;
            hi = b.hi;
        }
        if (cloudField) {
            const cloud::Medium& m = cloudField->medium;
            lo = glm::min(lo, m.origin);
            hi = glm::max(hi, m.position(m.dims - glm::ivec3(1)));
        }
        if (lo.x > hi.x) throw InvalidArgument(a.scene + ": nothing to show (no meshes, and no --cloud)");
        const double diag = glm::length(hi - lo);
        objectRadius = 0.05 * diag;
        object = fields::sphereMesh(glm::dvec3(0.0), 1.0, 3);
        loadPrtObjects();
        objectAt = 0.5 * (lo + hi);
        if (!a.objectAt.empty()) objectAt = parsePoint(a.objectAt, "--object-at", kMaxSceneCoordinate);
        target = 0.5 * (lo + hi);
        distance = 1.3 * diag;
        if (!a.camera.empty()) {
            glm::dvec3 eye(0.0), tgt(0.0);
            parseCamera(a.camera, eye, tgt, fov);
            fixedEye = eye;
            target = tgt;
        }
        buildScene();
        buildGizmos();
        fields::AoFieldOptions ao;
        ao.resolution = 8;
        ao.rays = 256;
        objectAo = fields::AoField::bake(object, ao);
    }

    // The --prt files: each a transfer of the same mesh (the first one's triangles drawn), its
    // bounding box centred on the object's place and scaled to the default object's size
    // unless --prt-scale says otherwise. The AO field that darkens the scene is of that mesh.
    void loadPrtObjects() {
        if (args.prt.empty()) return;
        if (!probes) throw InvalidArgument("--prt: expected --probes too (the bake that lights the object)");
        for (const std::string& file : args.prt) {
            PrtObject o;
            o.file = file;
            o.field = prt::parseTransferFile(readFileBytes(file, "a PRT transfer file"), file);
            if (o.field.triangles.empty()) throw FileError(file + ": triangles: expected the object's triangles (a version 2 file; rebake it with nimbus prt bake)");
            if (!prtObjects.empty() && (o.field.vertexCount() != prtObjects.front().field.vertexCount() || o.field.triangles != prtObjects.front().field.triangles))
                throw FileError(file + ": expected the same mesh as " + prtObjects.front().file + " (each --prt file a transfer of one object)");
            o.packed = prt::packTransfer(o.field);
            prtObjects.push_back(std::move(o));
        }
        const prt::TransferField& f = prtObjects.front().field;
        const glm::dvec3 a(prtObjects.front().packed.boxLo), b(prtObjects.front().packed.boxHi);
        prtCentre = 0.5 * (a + b);
        const double radius = std::max(0.5 * glm::length(b - a), 1e-12);
        prtScale = args.prtScale > 0.0 ? args.prtScale : objectRadius / radius;
        objectRadius = prtScale * radius;
        object = {};
        object.name = "prt object";
        for (const glm::vec3& p : f.positions) object.positions.push_back(glm::vec3((glm::dvec3(p) - prtCentre) / radius)); // unit size, for the AO field
        object.triangles = f.triangles;
        prtRadiance.resize(f.vertexCount());
    }

    std::string shadingName() const {
        if (prtObjects.empty()) return "plain";
        return prtShown < prtObjects.size() ? std::string("prt ") + prt::transferKindName(prtObjects[prtShown].field.kind) : "plain";
    }

    glm::dvec3 irradiance(const glm::dvec3& p, const glm::dvec3& n) const {
        if (probes) return glm::dvec3(probes->irradiance(glm::vec3(p), glm::vec3(n)));
        // No probes: a sky from above and a little from the side, so shapes read.
        return kPi * glm::dvec3(0.35 + 0.25 * n.y + 0.1 * n.x);
    }

    void buildScene() {
        const double diag = glm::length(hi - lo);
        std::vector<glm::dvec3>& pos = scenePos;
        std::vector<glm::dvec3> col;
        std::vector<double> lum;
        for (const scene::Mesh& m : sc.meshes)
            for (std::size_t t = 0; t < m.triangles.size(); ++t) {
                const glm::uvec3 tri = m.triangles[t];
                const glm::dvec3 a(m.positions[tri.x]), b(m.positions[tri.y]), c(m.positions[tri.z]);
                const glm::dvec3 face = glm::normalize(glm::cross(b - a, c - a));
                const glm::dvec3 albedo = m.materials.empty() ? glm::dvec3(0.7) : sc.materials[m.materials[t]].albedo;
                const glm::dvec3 na = m.normals.empty() ? face : glm::dvec3(m.normals[tri.x]);
                const glm::dvec3 nb = m.normals.empty() ? face : glm::dvec3(m.normals[tri.y]);
                const glm::dvec3 nc = m.normals.empty() ? face : glm::dvec3(m.normals[tri.z]);
                // Large triangles are split (edges up to 1/80 of the scene's diagonal, at most
                // 32 × 32 pieces) so that per-vertex light — the probes' and the object's AO —
                // has vertices to land on.
                const double edge = std::max({glm::length(b - a), glm::length(c - b), glm::length(a - c)});
                const int pieces = std::clamp(int(std::ceil(edge / (diag / 80.0))), 1, 32);
                auto vertex = [&](int i, int j) {
                    const double u = double(i) / pieces, v = double(j) / pieces;
                    const glm::dvec3 p = a + u * (b - a) + v * (c - a);
                    const glm::dvec3 n = glm::normalize((1.0 - u - v) * na + u * nb + v * nc);
                    const glm::dvec3 e = irradiance(p + 1e-3 * n, n);
                    pos.push_back(p);
                    sceneNormal.push_back(n);
                    col.push_back(albedo * e / kPi);
                    lum.push_back(luminance(albedo * e / kPi));
                };
                for (int j = 0; j < pieces; ++j)
                    for (int i = 0; i + j < pieces; ++i) {
                        vertex(i, j);
                        vertex(i + 1, j);
                        vertex(i, j + 1);
                        if (i + j + 1 < pieces) {
                            vertex(i + 1, j);
                            vertex(i + 1, j + 1);
                            vertex(i, j + 1);
                        }
                    }
            }
        // Exposure: the 95th percentile of the displayed radiance maps to 0.8.
        std::vector<double> sorted = lum;
        std::sort(sorted.begin(), sorted.end());
        const double p95 = sorted.empty() ? 1.0 : sorted[std::min(sorted.size() - 1, std::size_t(0.95 * double(sorted.size())))];
        exposure = p95 > 0.0 ? 0.8 / p95 : 1.0;
        sceneTris = {};
        sceneColour.clear();
        darkened.assign(pos.size(), 0);
        for (std::size_t k = 0; k < pos.size(); ++k) {
            sceneColour.push_back(exposure * col[k]);
            sceneTris.add(pos[k], sceneColour.back());
        }
    }

    // The object darkens what is around it: the scene's vertices within its AO field's reach
    // are recoloured by (1 − AO) each frame.
    void applyObjectAo() {
        fields::Placement at;
        at.translation = objectAt;
        at.scale = objectRadius;
        const fields::AoInstance inst{&objectAo, at};
        const double reach = objectAo.outerRadius() * objectRadius;
        for (std::size_t k = 0; k < scenePos.size(); ++k) {
            const double d2 = glm::dot(scenePos[k] - objectAt, scenePos[k] - objectAt);
            const bool near = d2 < reach * reach;
            if (!near && !darkened[k]) continue;
            const double open = near ? 1.0 - fields::ambientOcclusion(std::span(&inst, 1), scenePos[k], sceneNormal[k]) : 1.0;
            const glm::dvec3 c = fogged(k, open * sceneColour[k]);
            float* rgba = &sceneTris.rgba[4 * k];
            rgba[0] = srgb(c.x);
            rgba[1] = srgb(c.y);
            rgba[2] = srgb(c.z);
            darkened[k] = near;
        }
    }

    // A scene vertex's displayed colour `c` seen through the fog.
    glm::dvec3 fogged(std::size_t k, const glm::dvec3& c) const { return fogAdd.empty() ? c : fogAdd[k] + fogT[k] * c; }
    // Any point's (the object's vertices).
    glm::dvec3 fogged(const glm::dvec3& p, const glm::dvec3& c) const {
        if (!fogGrid) return c;
        double u = 0.0, v = 0.0, d = 0.0;
        if (!fogCamera->project(p, u, v, d)) return c;
        const glm::vec4 f = runtime::lookupFroxels(fogGrid->grid, fogGrid->integrated, float(u), float(v), float(d));
        return exposure * glm::dvec3(f) + double(f.w) * c;
    }

    // The fog for the camera where it is now (nothing to do without media or probes, or when
    // the camera has not moved): a froxel grid of 96 × 64 × 48 to the fog's far side, looked up
    // at every vertex.
    void updateFog() {
        if (!probes || sc.media.empty()) return;
        const glm::dvec3 e = eye();
        if (fogGrid && e == fogEye && target == fogTarget) return;
        const auto t0 = std::chrono::steady_clock::now();
        if (!tracer) tracer = std::make_unique<scene::RayTracer>(sc);
        fogEye = e;
        fogTarget = target;
        fogCamera.emplace(e, target, fov, double(width) / height);
        runtime::FroxelGrid grid;
        grid.width = 96;
        grid.height = 64;
        grid.depth = 48;
        const double far = fogFarDistance(sc, e);
        const double diag = glm::length(hi - lo);
        grid.nearDistance = float(std::max(0.01 * diag, 1e-3));
        grid.farDistance = float(std::max(far, 2.0 * double(grid.nearDistance)));
        fogGrid = fogFroxels(sc, *probes, *fogCamera, grid, FogLighting::Full, tracer.get());
        fogAdd.assign(scenePos.size(), glm::dvec3(0.0));
        fogT.assign(scenePos.size(), 1.0);
        tbb::parallel_for(std::size_t(0), scenePos.size(), [&](std::size_t k) {
            double u = 0.0, v = 0.0, d = 0.0;
            if (!fogCamera->project(scenePos[k], u, v, d)) return;
            const glm::vec4 f = runtime::lookupFroxels(fogGrid->grid, fogGrid->integrated, float(u), float(v), float(d));
            fogAdd[k] = exposure * glm::dvec3(f);
            fogT[k] = double(f.w);
            const glm::dvec3 c = fogged(k, sceneColour[k]);
            float* rgba = &sceneTris.rgba[4 * k];
            rgba[0] = srgb(c.x);
            rgba[1] = srgb(c.y);
            rgba[2] = srgb(c.z);
        });
        darkened.assign(scenePos.size(), 0); // every vertex recoloured: the object's AO goes on top again
        fogMs = 1e3 * std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    }

    void buildGizmos() {
        gizmoPoints = {};
        if (!probes) return;
        const lattice::ProbeField& f = probes->field();
        for (std::size_t i = 0; i < f.probeCapacity(); ++i) {
            if (!f.inLattice(i)) continue;
            const glm::dvec3 p = f.layout.position(f.probeCoord(i));
            if (!(f.flags[i] & lattice::kProbeValid)) {
                gizmoPoints.add(p, {1.0, 0.0, 1.0});
                continue;
            }
            gizmoPoints.add(p, exposure * 0.8 * irradiance(p, {0, 1, 0}) / kPi);
        }
    }

    void relightCloud() {
        if (!cloudField || !lightChanged) return;
        lightChanged = false;
        const glm::dmat3 R = sh::rotationAboutAxis({0, 1, 0}, lightAzimuth) * sh::rotationAboutAxis({1, 0, 0}, lightElevation - 0.7);
        const sh::RadianceSH light = sh::ShRotation(R, cloudField->order).apply(cloud::builtInSky(cloudField->order));
        cloud::relight(*cloudField, light, cloudRadiance);
        const cloud::Medium& m = cloudField->medium;
        if (cloudVoxels.empty()) {
            // At most ~150k points: every s-th voxel along each axis.
            const std::size_t active = m.activeCount();
            const int stride = std::max(1, int(std::ceil(std::cbrt(double(active) / 150000.0))));
            for (int z = 0; z < m.dims.z; z += stride)
                for (int y = 0; y < m.dims.y; y += stride)
                    for (int x = 0; x < m.dims.x; x += stride) {
                        const std::size_t i = m.index({x, y, z});
                        if (m.density[i] > 0.0f) cloudVoxels.push_back(i);
                    }
        }
        cloudPoints = {};
        for (std::size_t i : cloudVoxels) {
            const double sigma = m.extinction(i);
            const double alpha = 1.0 - std::exp(-sigma * m.voxelSize * 2.0);
            const glm::dvec3 J(cloudRadiance[3 * i], cloudRadiance[3 * i + 1], cloudRadiance[3 * i + 2]);
            cloudPoints.add(m.position(m.coord(i)), 0.6 * J, alpha);
        }
    }

    // The dynamic object's vertices, lit by the runtime library where they are.
    Batch objectTris() {
        if (!prtObjects.empty()) return prtTris();
        Batch b;
        objectMean = glm::dvec3(0.0);
        int count = 0;
        for (const glm::uvec3& tri : object.triangles)
            for (int k = 0; k < 3; ++k) {
                const glm::dvec3 n = glm::normalize(glm::dvec3(object.positions[tri[k]]));
                const glm::dvec3 p = objectAt + objectRadius * n;
                const glm::dvec3 c = 0.8 * irradiance(p, n) / kPi;
                objectMean += c;
                ++count;
                b.add(p, fogged(p, exposure * c));
            }
        objectMean /= double(std::max(count, 1));
        return b;
    }

    // The PRT object: its transfer under the probes' lighting at its centre (or, plain, the
    // probes' irradiance at each vertex), interpolated over its triangles by the rasteriser.
    Batch prtTris() {
        const prt::TransferField& f = prtObjects.front().field;
        prt::ObjectPose pose;
        pose.scale = prtScale;
        pose.translation = objectAt - prtScale * prtCentre;
        if (prtShown < prtObjects.size()) {
            const PrtObject& o = prtObjects[prtShown];
            prt::shade(o.packed, prt::lightObject(*probes, o.packed, pose), prtRadiance);
        } else {
            for (std::size_t v = 0; v < f.vertexCount(); ++v)
                prtRadiance[v] = f.albedo[v] / float(kPi) * glm::vec3(irradiance(pose.toWorld(glm::dvec3(f.positions[v])), glm::dvec3(f.normals[v])));
        }
        Batch b;
        objectMean = glm::dvec3(0.0);
        for (const glm::vec3& r : prtRadiance) objectMean += glm::dvec3(r) / double(prtRadiance.size());
        for (const glm::uvec3& tri : f.triangles)
            for (int k = 0; k < 3; ++k) {
                const glm::dvec3 p = pose.toWorld(glm::dvec3(f.positions[tri[k]]));
                b.add(p, fogged(p, exposure * glm::dvec3(prtRadiance[tri[k]])));
            }
        return b;
    }

    glm::dvec3 eye() const {
        if (fixedEye) return *fixedEye;
        return target + distance * glm::dvec3(std::cos(pitch) * std::sin(yaw), std::sin(pitch), std::cos(pitch) * std::cos(yaw));
    }

    void draw(double frameMs) {
        glViewport(0, 0, width, height);
        glClearColor(0.08f, 0.08f, 0.1f, 1.0f);
        glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
        glEnable(GL_DEPTH_TEST);
        const double diag = glm::length(hi - lo);
        lookAt(eye(), target, fov, double(width) / height, 0.01 * diag, 20.0 * diag);
        // Back faces culled: from outside a closed room one sees in through its far walls.
        glEnable(GL_CULL_FACE);
        glFrontFace(GL_CCW);
        glCullFace(GL_BACK);
        updateFog();
        applyObjectAo();
        sceneTris.draw(GL_TRIANGLES);
        objectTris().draw(GL_TRIANGLES);
        glDisable(GL_CULL_FACE);
        if (showGizmos) {
            glPointSize(6.0f);
            gizmoPoints.draw(GL_POINTS);
        }
        if (cloudField) {
            relightCloud();
            glEnable(GL_BLEND);
            glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
            glDepthMask(GL_FALSE);
            glPointSize(3.0f);
            cloudPoints.draw(GL_POINTS);
            glDepthMask(GL_TRUE);
            glDisable(GL_BLEND);
        }
        char text[64];
        std::snprintf(text, sizeof text, "frame %.1f ms", frameMs);
        drawText(text, 10, 10, 2, width, height);
    }
};

void runView(const ViewArgs& a) {
    const auto [w, h] = parseImageSize(a.size);
    if (a.frames < 1) throw InvalidArgument("--frames: expected 1 or more, got " + std::to_string(a.frames));
    AtomicOutputSet outputs; // checked before any work
    for (const std::string& in : {a.scene, a.probes, a.cloud}) outputs.addInput(in);
    for (const std::string& in : a.prt) outputs.addInput(in);
    if (!(a.prtScale >= 0.0 && a.prtScale < 1e6)) throw InvalidArgument("--prt-scale: expected a factor > 0 (0: the default object's size)");
    const std::filesystem::path shot = outputs.add(a.screenshot, "--screenshot");
    if (!a.screenshot.empty()) ensureDisplay("view --screenshot", w, h);
    Viewer v(a, w, h);

    glfwSetErrorCallback([](int code, const char* what) { std::fprintf(stderr, "GLFW error %d: %s\n", code, what); });
    if (glfwInit() != GLFW_TRUE)
        throw FileError("view: no display to open a window on (DISPLAY is unset or unusable); for a screenshot, pass --screenshot (it starts its own Xvfb)");
    struct Terminate {
        ~Terminate() { glfwTerminate(); }
    } terminate;
    const bool headless = !a.screenshot.empty();
    if (headless) glfwWindowHint(GLFW_VISIBLE, GLFW_FALSE);
    glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 2);
    glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 1);
    GLFWwindow* win = glfwCreateWindow(w, h, ("nimbus view - " + a.scene).c_str(), nullptr, nullptr);
    if (!win) throw FileError("view: could not create an OpenGL 2.1 window");
    glfwMakeContextCurrent(win);
    glfwSwapInterval(headless ? 0 : 1);
    glfwSetWindowUserPointer(win, &v);
    glfwSetScrollCallback(win, [](GLFWwindow* wnd, double, double dy) {
        auto* self = static_cast<Viewer*>(glfwGetWindowUserPointer(wnd));
        self->distance *= std::pow(0.9, dy);
    });
    glfwSetKeyCallback(win, [](GLFWwindow* wnd, int key, int, int action, int) {
        auto* self = static_cast<Viewer*>(glfwGetWindowUserPointer(wnd));
        if (action == GLFW_PRESS && key == GLFW_KEY_ESCAPE) glfwSetWindowShouldClose(wnd, GLFW_TRUE);
        if (action == GLFW_PRESS && key == GLFW_KEY_G) self->showGizmos = !self->showGizmos;
        if (action == GLFW_PRESS && key == GLFW_KEY_T && !self->prtObjects.empty()) {
            self->prtShown = (self->prtShown + 1) % (self->prtObjects.size() + 1);
            glfwSetWindowTitle(wnd, ("nimbus view - " + self->args.scene + " - object: " + self->shadingName()).c_str());
        }
    });

    std::vector<double> frameMs;
    double lastX = 0.0, lastY = 0.0;
    glfwGetCursorPos(win, &lastX, &lastY);
    auto last = std::chrono::steady_clock::now();
    for (int frame = 0; headless ? frame < a.frames : !glfwWindowShouldClose(win); ++frame) {
        const auto now = std::chrono::steady_clock::now();
        const double dt = std::chrono::duration<double>(now - last).count();
        last = now;
        if (!headless) {
            // Object: W/S along −Z/+Z, A/D along −X/+X, Q/E down/up; 0.3 scene diagonals a second.
            const double step = 0.3 * glm::length(v.hi - v.lo) * dt;
            const std::pair<int, glm::dvec3> moves[] = {{GLFW_KEY_W, {0, 0, -1}}, {GLFW_KEY_S, {0, 0, 1}}, {GLFW_KEY_A, {-1, 0, 0}},
                                                        {GLFW_KEY_D, {1, 0, 0}},  {GLFW_KEY_Q, {0, -1, 0}}, {GLFW_KEY_E, {0, 1, 0}}};
            for (const auto& [key, dir] : moves)
                if (glfwGetKey(win, key) == GLFW_PRESS) v.objectAt += step * dir;
            double x = 0.0, y = 0.0;
            glfwGetCursorPos(win, &x, &y);
            if (glfwGetMouseButton(win, GLFW_MOUSE_BUTTON_LEFT) == GLFW_PRESS && (x != lastX || y != lastY)) {
                v.lightAzimuth += 0.01 * (x - lastX);
                v.lightElevation = std::clamp(v.lightElevation - 0.01 * (y - lastY), -1.5, 1.5);
                v.lightChanged = true;
            }
            if (glfwGetMouseButton(win, GLFW_MOUSE_BUTTON_RIGHT) == GLFW_PRESS) {
                v.yaw -= 0.01 * (x - lastX);
                v.pitch = std::clamp(v.pitch + 0.01 * (y - lastY), -1.5, 1.5);
                v.fixedEye.reset();
            }
            lastX = x;
            lastY = y;
        }
        const auto t0 = std::chrono::steady_clock::now();
        v.draw(frameMs.empty() ? 0.0 : frameMs.back());
        glFinish();
        frameMs.push_back(1e3 * std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        if (!headless) {
            glfwSwapBuffers(win);
            glfwPollEvents();
        }
    }
    if (headless) {
        std::vector<unsigned char> px(std::size_t(w) * std::size_t(h) * 3);
        glPixelStorei(GL_PACK_ALIGNMENT, 1);
        glReadBuffer(GL_BACK);
        glReadPixels(0, 0, w, h, GL_RGB, GL_UNSIGNED_BYTE, px.data());
        image::Image img(w, h);
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x)
                for (int c = 0; c < 3; ++c) // GL rows run bottom-up; the image's top-down; bytes are sRGB
                    img.pixel(x, y)[c] = image::srgbToLinear(float(px[(std::size_t(h - 1 - y) * std::size_t(w) + std::size_t(x)) * 3 + std::size_t(c)]) / 255.0f);
        outputs.write(shot, [&](const std::filesystem::path& p) { image::writeImage(p, img); });
        outputs.commitAll();
    }
    glfwDestroyWindow(win);
    if (a.json) {
        nlohmann::json j{{"frames", frameMs.size()},
                         {"frame_ms", frameMs},
                         {"object_at", {v.objectAt.x, v.objectAt.y, v.objectAt.z}},
                         {"object_mean_radiance", {v.objectMean.x, v.objectMean.y, v.objectMean.z}},
                         {"object_shading", v.shadingName()},
                         {"exposure", v.exposure},
                         {"screenshot", a.screenshot}};
        if (v.fogGrid) // the scene's fog: its last froxel grid and what the fog update took
            j["fog"] = {{"froxels", {v.fogGrid->grid.width, v.fogGrid->grid.height, v.fogGrid->grid.depth}},
                        {"froxels_in_media", v.fogGrid->inMedia},
                        {"in_scatter_ms", v.fogGrid->inScatterMs},
                        {"fog_ms", v.fogMs}};
        std::printf("%s\n", j.dump(2).c_str());
    } else if (headless) {
        std::printf("view: %zu frames, last %.1f ms -> %s\n", frameMs.size(), frameMs.back(), a.screenshot.c_str());
    }
}

} // namespace

void addViewCommand(CLI::App& app) {
    auto va = std::make_shared<ViewArgs>();
    CLI::App* cmd = app.add_subcommand("view", "Interactive viewer: the scene lit by probes, a dynamic object, probe gizmos, a relit cloud");
    cmd->add_option("scene", va->scene, "Scene JSON")->required();
    cmd->add_option("--probes", va->probes, "Probe field (.nprobe) that lights the scene and the object");
    cmd->add_option("--cloud", va->cloud, "Cloud transfer (.vdb from 'nimbus cloud precompute'), relit as its light moves");
    cmd->add_option("--object-at", va->objectAt, "Start position of the dynamic object x,y,z [m] (default: the scene's centre)");
    cmd->add_option("--prt", va->prt, "The dynamic object as a PRT object (.nprt; repeat for its other transfer kinds, T cycles them)");
    cmd->add_option("--prt-scale", va->prtScale, "Metres per unit of the PRT object's file (0: the default object's size)")->capture_default_str();
    cmd->add_flag("--gizmos", va->gizmos, "Show the probe gizmos from the start (G toggles)");
    cmd->add_option("--camera", va->camera, "eye_x,eye_y,eye_z,target_x,target_y,target_z[,fov_degrees]");
    cmd->add_option("--size", va->size, "Window size WxH")->capture_default_str();
    cmd->add_option("--screenshot", va->screenshot, "Headless: draw --frames frames in a hidden window and write the last as a PNG");
    cmd->add_option("--frames", va->frames, "Frames to draw with --screenshot")->capture_default_str();
    cmd->add_flag("--json", va->json, "Print frame times and the object's mean radiance as JSON");
    cmd->callback([va] { runView(*va); });
}

} // namespace nimbus::tools
