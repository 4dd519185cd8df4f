#include <nimbus/export/export.h>

#include <nimbus/core/atomic_file.h>
#include <nimbus/core/binary_io.h>
#include <nimbus/core/error.h>
#include <nimbus/sh/convolution.h>
#include <nimbus/vdb/vdb_file.h>

#include <openvdb/openvdb.h>
#include <vtkCellArray.h>
#include <vtkFloatArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkUnsignedCharArray.h>
#include <vtkXMLPolyDataWriter.h>

#include <cstdio>
#include <string>
#include <vector>

namespace nimbus::exporter {

namespace {

std::string coeffName(int i) {
    char buf[16];
    std::snprintf(buf, sizeof buf, "sh_%02d", i);
    return buf;
}

std::vector<std::size_t> bakedProbes(const lattice::ProbeField& f) {
    std::vector<std::size_t> out;
    for (std::size_t i = 0; i < f.probeCapacity(); ++i)
        if (f.inLattice(i)) out.push_back(i);
    return out;
}

} // namespace

namespace {

// VTK's XML writer reports some write failures but not all: a finished file ends with its
// closing tag.
void requireVtkFileComplete(const std::filesystem::path& written, const std::string& name) {
    if (fileTail(written, 32).find("</VTKFile>") == std::string::npos)
        throw FileError(name + ": could not be written (the file is incomplete: is the disk full?)");
}

// The grid or array of a runtime light's per-probe visibility.
std::string visibilityName(const lattice::RuntimeLight& l) { return "visibility_" + l.name; }
std::string edgeDistanceName(const lattice::RuntimeLight& l) { return "edge_distance_" + l.name; }

} // namespace

void writeVdb(const std::filesystem::path& path, const lattice::ProbeField& f) {
    openvdb::initialize();
    openvdb::math::Transform::Ptr xf = openvdb::math::Transform::createLinearTransform(f.layout.spacing);
    xf->postTranslate(openvdb::Vec3d(f.layout.origin.x, f.layout.origin.y, f.layout.origin.z));
    const int n = f.coefficientCount();
    openvdb::GridPtrVec grids;
    std::vector<openvdb::Vec3SGrid::Ptr> sh(static_cast<std::size_t>(n)), grad(f.hasGradients ? static_cast<std::size_t>(n) * 3 : 0);
    const char* axes[3] = {"ddx", "ddy", "ddz"};
    for (int k = 0; k < n; ++k) {
        sh[std::size_t(k)] = openvdb::Vec3SGrid::create(openvdb::Vec3s(0.0f));
        sh[std::size_t(k)]->setName(coeffName(k));
        if (f.hasGradients)
            for (int a = 0; a < 3; ++a) {
                auto g = openvdb::Vec3SGrid::create(openvdb::Vec3s(0.0f));
                g->setName(coeffName(k) + "_" + axes[a]);
                grad[std::size_t(k) * 3 + std::size_t(a)] = g;
            }
    }
    auto valid = openvdb::FloatGrid::create(0.0f);
    valid->setName("valid");
    auto flags = openvdb::Int32Grid::create(0);
    flags->setName("flags");
    std::vector<openvdb::FloatGrid::Ptr> visibility; // one per runtime light: "visibility_<name>"
    for (const lattice::RuntimeLight& l : f.runtimeLights) {
        visibility.push_back(openvdb::FloatGrid::create(0.0f));
        visibility.back()->setName(visibilityName(l));
    }
    std::vector<openvdb::FloatGrid::Ptr> edges; // with shadow-edge distances: "edge_distance_<name>" [m]
    if (f.hasEdgeDistances)
        for (const lattice::RuntimeLight& l : f.runtimeLights) {
            edges.push_back(openvdb::FloatGrid::create(0.0f));
            edges.back()->setName(edgeDistanceName(l));
        }
    for (std::size_t i : bakedProbes(f)) {
        const glm::ivec3 p = f.probeCoord(i);
        const openvdb::Coord c(p.x, p.y, p.z);
        const float* s = f.shOf(i);
        for (int k = 0; k < n; ++k) {
            sh[std::size_t(k)]->tree().setValue(c, openvdb::Vec3s(s[3 * k], s[3 * k + 1], s[3 * k + 2]));
            if (f.hasGradients) {
                const float* g = f.gradientOf(i) + 9 * k;
                for (int a = 0; a < 3; ++a) grad[std::size_t(k) * 3 + std::size_t(a)]->tree().setValue(c, openvdb::Vec3s(g[a], g[3 + a], g[6 + a]));
            }
        }
        const std::uint8_t fl = f.flags[i];
        valid->tree().setValue(c, (fl & lattice::kProbeValid) ? 1.0f : (fl & lattice::kProbeFilled) ? 0.5f : 0.0f);
        flags->tree().setValue(c, int(fl));
        for (std::size_t l = 0; l < visibility.size(); ++l) visibility[l]->tree().setValue(c, f.visibilityOf(i)[l]);
        for (std::size_t l = 0; l < edges.size(); ++l) edges[l]->tree().setValue(c, f.edgeDistanceOf(i)[l]);
    }
    auto add = [&](openvdb::GridBase::Ptr g) {
        g->setTransform(xf);
        g->setGridClass(openvdb::GRID_UNKNOWN);
        g->insertMeta("nimbus_order", openvdb::Int32Metadata(f.order));
        g->insertMeta("nimbus_units", openvdb::StringMetadata("radiance SH [W sr^-1 m^-2]; gradients per metre"));
        g->insertMeta("nimbus_bake", openvdb::StringMetadata(f.bakeParameters));
        grids.push_back(g);
    };
    for (auto& g : sh) add(g);
    for (auto& g : grad) add(g);
    add(valid);
    add(flags);
    for (auto& g : visibility) add(g);
    for (auto& g : edges) add(g);
    vdb::writeVdbFile(path, openvdb::GridCPtrVec(grids.begin(), grids.end()));
}

void writeVtk(const std::filesystem::path& path, const lattice::ProbeField& f) {
    // Every level's probes, level 0 first (a finer level's: those its refined cells use).
    std::vector<std::pair<std::size_t, std::size_t>> probes; // (level, slot)
    for (std::size_t i : bakedProbes(f)) probes.emplace_back(0, i);
    for (std::size_t k = 1; k <= f.levels.size(); ++k)
        for (std::size_t i : bakedProbes(f.level(k)))
            if (f.level(k).flags[i] != 0) probes.emplace_back(k, i);
    const int n = f.coefficientCount();
    vtkNew<vtkPoints> points;
    vtkNew<vtkCellArray> verts;
    auto u8 = [&](const char* name) {
        vtkNew<vtkUnsignedCharArray> a;
        a->SetName(name);
        a->SetNumberOfTuples(vtkIdType(probes.size()));
        return a;
    };
    auto fl = [&](const std::string& name, int comps) {
        vtkNew<vtkFloatArray> a;
        a->SetName(name.c_str());
        a->SetNumberOfComponents(comps);
        a->SetNumberOfTuples(vtkIdType(probes.size()));
        return a;
    };
    auto valid = u8("valid");
    auto level = u8("level");
    auto refined = u8("refined");
    auto relocated = u8("relocated");
    auto filled = u8("filled");
    auto offset = fl("capture_offset", 3);
    std::vector<vtkSmartPointer<vtkFloatArray>> shArrays, gradArrays, irr;
    for (int k = 0; k < n; ++k) {
        shArrays.push_back(fl(coeffName(k), 3));
        if (f.hasGradients) gradArrays.push_back(fl(coeffName(k) + "_gradient", 9));
    }
    static const struct {
        const char* name;
        glm::dvec3 n;
    } kAxes[] = {{"irradiance_+X", {1, 0, 0}}, {"irradiance_-X", {-1, 0, 0}}, {"irradiance_+Y", {0, 1, 0}},
                 {"irradiance_-Y", {0, -1, 0}}, {"irradiance_+Z", {0, 0, 1}}, {"irradiance_-Z", {0, 0, -1}}};
    for (const auto& a : kAxes) irr.push_back(fl(a.name, 3));
    std::vector<vtkSmartPointer<vtkFloatArray>> visibility;
    for (const lattice::RuntimeLight& l : f.runtimeLights) visibility.push_back(fl(visibilityName(l), 1));
    std::vector<vtkSmartPointer<vtkFloatArray>> edges;
    if (f.hasEdgeDistances)
        for (const lattice::RuntimeLight& l : f.runtimeLights) edges.push_back(fl(edgeDistanceName(l), 1));
    sh::RadianceSH s(f.order);
    for (vtkIdType id = 0; id < vtkIdType(probes.size()); ++id) {
        const auto [k, i] = probes[std::size_t(id)];
        const lattice::ProbeField& lf = f.level(k);
        level->SetValue(id, static_cast<unsigned char>(k));
        refined->SetValue(id, (lf.flags[i] & lattice::kProbeRefined) ? 1 : 0);
        const glm::dvec3 off(glm::vec3(lf.offsets[3 * i], lf.offsets[3 * i + 1], lf.offsets[3 * i + 2]));
        const glm::dvec3 p = lf.layout.position(lf.probeCoord(i)) + off;
        points->InsertNextPoint(p.x, p.y, p.z);
        verts->InsertNextCell(1, &id);
        valid->SetValue(id, (lf.flags[i] & lattice::kProbeValid) ? 1 : 0);
        relocated->SetValue(id, (lf.flags[i] & lattice::kProbeRelocated) ? 1 : 0);
        filled->SetValue(id, (lf.flags[i] & lattice::kProbeFilled) ? 1 : 0);
        offset->SetTuple3(id, off.x, off.y, off.z);
        for (std::size_t l = 0; l < visibility.size(); ++l) visibility[l]->SetValue(id, lf.visibilityOf(i)[l]);
        for (std::size_t l = 0; l < edges.size(); ++l) edges[l]->SetValue(id, lf.edgeDistanceOf(i)[l]);
        const float* c = lf.shOf(i);
        for (int j = 0; j < n; ++j) {
            shArrays[std::size_t(j)]->SetTuple3(id, double(c[3 * j]), double(c[3 * j + 1]), double(c[3 * j + 2]));
            s[std::size_t(j)] = glm::dvec3(glm::vec3(c[3 * j], c[3 * j + 1], c[3 * j + 2]));
            if (f.hasGradients) { // a finer level has none: zeros
                const float* g = lf.hasGradients ? lf.gradientOf(i) + 9 * j : nullptr;
                double t[9];
                for (int q = 0; q < 9; ++q) t[q] = g ? double(g[q]) : 0.0;
                gradArrays[std::size_t(j)]->SetTuple(id, t);
            }
        }
        const sh::IrradianceSH e = sh::irradianceFromRadiance(s);
        for (int a = 0; a < 6; ++a) {
            const glm::dvec3 v = sh::evalIrradiance(e, kAxes[a].n);
            irr[std::size_t(a)]->SetTuple3(id, v.x, v.y, v.z);
        }
    }
    vtkNew<vtkPolyData> poly;
    poly->SetPoints(points);
    poly->SetVerts(verts);
    vtkPointData* pd = poly->GetPointData();
    pd->AddArray(valid);
    pd->AddArray(level);
    pd->AddArray(refined);
    pd->AddArray(relocated);
    pd->AddArray(filled);
    pd->AddArray(offset);
    for (auto& a : shArrays) pd->AddArray(a);
    for (auto& a : gradArrays) pd->AddArray(a);
    for (auto& a : irr) pd->AddArray(a);
    for (auto& a : visibility) pd->AddArray(a);
    for (auto& a : edges) pd->AddArray(a);
    pd->SetActiveScalars("irradiance_+Y");
    AtomicOutput out(path);
    vtkNew<vtkXMLPolyDataWriter> writer;
    writer->SetFileName(out.path().string().c_str());
    writer->SetInputData(poly);
    writer->SetDataModeToBinary();
    if (writer->Write() != 1) throw FileError(path.string() + ": could not be written by VTK");
    requireVtkFileComplete(out.path(), path.string());
    out.commit();
}

} // namespace nimbus::exporter
