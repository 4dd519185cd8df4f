#include <nimbus/viz/probe_viz.h>

#include <nimbus/core/atomic_file.h>
#include <nimbus/core/binary_io.h>
#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/core/format.h>
#include <nimbus/image/image.h>
#include <nimbus/runtime/probe_volume.h>
#include <nimbus/sh/basis.h>
#include <nimbus/sh/convolution.h>

#include <glm/geometric.hpp>

#include <vtkActor.h>
#include <vtkArrowSource.h>
#include <vtkCamera.h>
#include <vtkCellArray.h>
#include <vtkDoubleArray.h>
#include <vtkFloatArray.h>
#include <vtkGlyph3D.h>
#include <vtkLookupTable.h>
#include <vtkNew.h>
#include <vtkOutlineSource.h>
#include <vtkPNGWriter.h>
#include <vtkCellData.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkScalarBarActor.h>
#include <vtkSphereSource.h>
#include <vtkTextActor.h>
#include <vtkTextProperty.h>
#include <vtkUnsignedCharArray.h>
#include <vtkVariant.h>
#include <vtkWindowToImageFilter.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

namespace nimbus::viz {

namespace {

double luminance(const glm::dvec3& c) { return 0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z; }

unsigned char srgb8(double linear) {
    const double v = std::clamp(linear, 0.0, 1.0);
    const double e = v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1.0 / 2.4) - 0.055;
    return static_cast<unsigned char>(std::lround(255.0 * e));
}

// The radiance SH of probe i as doubles.
sh::RadianceSH probeSH(const lattice::ProbeField& f, std::size_t i) {
    sh::RadianceSH s(f.order);
    const float* v = f.shOf(i);
    for (std::size_t k = 0; k < s.size(); ++k) s[k] = glm::dvec3(double(v[3 * k]), double(v[3 * k + 1]), double(v[3 * k + 2]));
    return s;
}

struct Probe {
    std::size_t index;
    glm::dvec3 position; // lattice position
    std::uint8_t flags;
};

std::vector<Probe> latticeProbes(const lattice::ProbeField& f) {
    std::vector<Probe> out;
    for (std::size_t i = 0; i < f.probeCapacity(); ++i)
        if (f.inLattice(i)) out.push_back({i, f.layout.position(f.probeCoord(i)), f.flags[i]});
    return out;
}

std::array<unsigned char, 3> stateColour(std::uint8_t flags) {
    if (flags & lattice::kProbeValid) return (flags & lattice::kProbeRelocated) ? kRelocatedColour : kValidColour;
    return (flags & lattice::kProbeFilled) ? kFilledColour : kInvalidMarker;
}

// A colour ramp from dark blue through teal and yellow to white (perceptually ordered).
void fillRamp(vtkLookupTable* lut, double lo, double hi) {
    const double stops[5][3] = {{0.05, 0.03, 0.25}, {0.10, 0.35, 0.60}, {0.20, 0.70, 0.55}, {0.95, 0.85, 0.25}, {1.0, 1.0, 0.95}};
    lut->SetNumberOfTableValues(256);
    for (int k = 0; k < 256; ++k) {
        const double t = k / 255.0 * 4.0;
        const int a = std::min(int(t), 3);
        const double u = t - a;
        lut->SetTableValue(k, stops[a][0] + u * (stops[a + 1][0] - stops[a][0]), stops[a][1] + u * (stops[a + 1][1] - stops[a][1]),
                           stops[a][2] + u * (stops[a + 1][2] - stops[a][2]), 1.0);
    }
    lut->SetTableRange(lo, hi);
}

vtkNew<vtkScalarBarActor> scalarBar(vtkLookupTable* lut, const std::string& title, int height) {
    const int font = std::clamp(height / 40, 8, 14);
    vtkNew<vtkScalarBarActor> bar;
    bar->SetLookupTable(lut);
    bar->SetTitle(title.c_str());
    bar->SetNumberOfLabels(5);
    bar->SetWidth(0.08);
    bar->SetHeight(0.55);
    bar->SetPosition(0.86, 0.15);
    bar->GetTitleTextProperty()->SetFontSize(font);
    bar->GetTitleTextProperty()->SetItalic(false);
    bar->GetTitleTextProperty()->SetShadow(false);
    bar->GetLabelTextProperty()->SetFontSize(font - 1);
    bar->GetLabelTextProperty()->SetItalic(false);
    bar->GetLabelTextProperty()->SetShadow(false);
    bar->UnconstrainedFontSizeOn();
    return bar;
}

// Adds a polydata actor with direct RGB vertex colours and no lighting (the colours are the
// light).
void addUnlit(vtkRenderer* r, vtkPolyData* pd) {
    vtkNew<vtkPolyDataMapper> m;
    m->SetInputData(pd);
    m->SetColorModeToDirectScalars();
    m->ScalarVisibilityOn();
    vtkNew<vtkActor> a;
    a->SetMapper(m);
    a->GetProperty()->LightingOff();
    r->AddActor(a);
}

// Spheres at the probes, each vertex coloured by `colour(probe, normal)`.
template <class Colour>
vtkNew<vtkPolyData> probeSpheres(const std::vector<Probe>& probes, double radius, Colour&& colour) {
    vtkNew<vtkSphereSource> src;
    src->SetRadius(radius);
    src->SetThetaResolution(20);
    src->SetPhiResolution(14);
    src->Update();
    vtkPolyData* tpl = src->GetOutput();
    const vtkIdType nv = tpl->GetNumberOfPoints();
    vtkDataArray* normals = tpl->GetPointData()->GetNormals();
    vtkNew<vtkPoints> pts;
    vtkNew<vtkCellArray> polys;
    vtkNew<vtkUnsignedCharArray> rgb;
    rgb->SetNumberOfComponents(3);
    rgb->SetName("colour");
    vtkIdType base = 0;
    for (const Probe& p : probes) {
        for (vtkIdType v = 0; v < nv; ++v) {
            double x[3], n[3];
            tpl->GetPoint(v, x);
            normals->GetTuple(v, n);
            pts->InsertNextPoint(p.position.x + x[0], p.position.y + x[1], p.position.z + x[2]);
            const std::array<unsigned char, 3> c = colour(p, glm::dvec3(n[0], n[1], n[2]));
            rgb->InsertNextTypedTuple(c.data());
        }
        vtkCellArray* tp = tpl->GetPolys();
        const vtkIdType* ids = nullptr;
        vtkIdType count = 0;
        for (tp->InitTraversal(); tp->GetNextCell(count, ids);) {
            std::vector<vtkIdType> shifted(static_cast<std::size_t>(count));
            for (vtkIdType k = 0; k < count; ++k) shifted[std::size_t(k)] = ids[k] + base;
            polys->InsertNextCell(count, shifted.data());
        }
        base += nv;
    }
    vtkNew<vtkPolyData> pd;
    pd->SetPoints(pts);
    pd->SetPolys(polys);
    pd->GetPointData()->SetScalars(rgb);
    return pd;
}

} // namespace

VizReport renderProbeField(const lattice::ProbeField& f, const VizOptions& o, const std::filesystem::path& png) {
    if (o.width < 16 || o.height < 16 || o.width > 8192 || o.height > 8192)
        throw InvalidArgument("viz: size: expected 16 to 8192 pixels each way, got " + std::to_string(o.width) + "x" + std::to_string(o.height));
    if (o.sliceAxis < 0 || o.sliceAxis > 2) throw InvalidArgument("viz: slice axis: expected 0 (x), 1 (y) or 2 (z)");
    if (o.mode == Mode::Gradients && !f.hasGradients)
        throw InvalidArgument("viz: gradients: the probe field was baked without gradients (expected one baked with BakeOptions::gradients)");
    if (!(o.exposure >= 0.0) || !(o.probeRadius >= 0.0)) throw InvalidArgument("viz: exposure and probe radius: expected >= 0");
    if (o.mode == Mode::Error) {
        if (o.errorPoints.empty()) throw InvalidArgument("viz: error: expected at least one error point (VizOptions::errorPoints)");
        const ErrorSlice& sl = o.errorSlice;
        if (sl.nu < 0 || sl.nv < 0 || sl.error.size() != std::size_t(sl.nu) * std::size_t(sl.nv))
            throw InvalidArgument("viz: error slice: expected nu × nv = " + std::to_string(std::int64_t(sl.nu) * sl.nv) + " values, got " +
                                  std::to_string(sl.error.size()));
    }
    if (!std::getenv("DISPLAY"))
        throw FileError("viz: no X display to render with (DISPLAY is unset): run under xvfb-run, or let 'nimbus viz' start it");

    const std::vector<Probe> probes = latticeProbes(f);
    VizReport rep;
    rep.probes = int(probes.size());
    for (const Probe& p : probes) {
        if (!(p.flags & lattice::kProbeValid)) ++rep.invalid;
        if (p.flags & lattice::kProbeRelocated) ++rep.relocated;
        if (p.flags & lattice::kProbeFilled) ++rep.filled;
    }
    const double spacing = f.layout.spacing;
    const double radius = o.probeRadius > 0.0 ? o.probeRadius : 0.18 * spacing;
    const glm::dvec3 lo = f.layout.origin, hi = f.layout.origin + spacing * glm::dvec3(f.layout.dims - glm::ivec3(1));

    // Exposure: the 95th percentile of the valid probes' brightest axis radiance E/π maps to 0.8.
    std::vector<double> bright;
    static const glm::dvec3 kAxes[6] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
    for (const Probe& p : probes) {
        if (!(p.flags & lattice::kProbeValid)) continue;
        const sh::RadianceSH s = probeSH(f, p.index);
        double m = 0.0;
        for (const glm::dvec3& a : kAxes) m = std::max(m, luminance(sh::irradiance(s, a)));
        bright.push_back(m);
    }
    std::sort(bright.begin(), bright.end());
    const double e95 = bright.empty() ? 1.0 : bright[std::min(bright.size() - 1, std::size_t(0.95 * double(bright.size())))];
    rep.exposure = o.exposure > 0.0 ? o.exposure : (e95 > 0.0 ? 0.8 * kPi / e95 : 1.0);

    vtkNew<vtkRenderer> ren;
    ren->SetBackground(0.11, 0.11, 0.13);
    vtkNew<vtkRenderWindow> win;
    win->SetOffScreenRendering(1);
    win->SetMultiSamples(0);
    win->SetSize(o.width, o.height);
    win->AddRenderer(ren);

    // Context: the scene's meshes, faint.
    if (o.context)
        for (const scene::Mesh& m : o.context->meshes) {
            vtkNew<vtkPoints> pts;
            for (const glm::vec3& p : m.positions) pts->InsertNextPoint(double(p.x), double(p.y), double(p.z));
            vtkNew<vtkCellArray> tris;
            for (const glm::uvec3& t : m.triangles) {
                const vtkIdType ids[3] = {vtkIdType(t.x), vtkIdType(t.y), vtkIdType(t.z)};
                tris->InsertNextCell(3, ids);
            }
            vtkNew<vtkPolyData> pd;
            pd->SetPoints(pts);
            pd->SetPolys(tris);
            vtkNew<vtkPolyDataMapper> mapper;
            mapper->SetInputData(pd);
            mapper->ScalarVisibilityOff();
            vtkNew<vtkActor> a;
            a->SetMapper(mapper);
            a->GetProperty()->SetColor(0.75, 0.75, 0.78);
            a->GetProperty()->SetOpacity(0.12);
            a->GetProperty()->BackfaceCullingOn();
            ren->AddActor(a);
        }
    // The lattice's outline.
    {
        vtkNew<vtkOutlineSource> box;
        box->SetBounds(lo.x, hi.x, lo.y, hi.y, lo.z, hi.z);
        vtkNew<vtkPolyDataMapper> m;
        m->SetInputConnection(box->GetOutputPort());
        vtkNew<vtkActor> a;
        a->SetMapper(m);
        a->GetProperty()->SetColor(0.45, 0.45, 0.5);
        ren->AddActor(a);
    }
    // Relocated probes: a line from the lattice position to the capture position.
    if (rep.relocated > 0) {
        vtkNew<vtkPoints> pts;
        vtkNew<vtkCellArray> lines;
        for (const Probe& p : probes) {
            if (!(p.flags & lattice::kProbeRelocated)) continue;
            const float* d = f.offsets.data() + 3 * p.index;
            const vtkIdType a = pts->InsertNextPoint(p.position.x, p.position.y, p.position.z);
            const vtkIdType b = pts->InsertNextPoint(p.position.x + double(d[0]), p.position.y + double(d[1]), p.position.z + double(d[2]));
            const vtkIdType ids[2] = {a, b};
            lines->InsertNextCell(2, ids);
        }
        vtkNew<vtkPolyData> pd;
        pd->SetPoints(pts);
        pd->SetLines(lines);
        vtkNew<vtkPolyDataMapper> m;
        m->SetInputData(pd);
        vtkNew<vtkActor> a;
        a->SetMapper(m);
        a->GetProperty()->SetColor(kRelocatedColour[0] / 255.0, kRelocatedColour[1] / 255.0, kRelocatedColour[2] / 255.0);
        a->GetProperty()->SetLineWidth(2.0);
        a->GetProperty()->LightingOff();
        ren->AddActor(a);
    }

    std::string modeName;
    vtkNew<vtkLookupTable> lut;
    switch (o.mode) {
    case Mode::Spheres: {
        modeName = "spheres (each probe shaded by its own SH irradiance)";
        auto pd = probeSpheres(probes, radius, [&](const Probe& p, const glm::dvec3& n) {
            if (!(p.flags & lattice::kProbeValid)) return kInvalidMarker;
            const glm::dvec3 e = sh::irradiance(probeSH(f, p.index), n) * (rep.exposure / kPi);
            return std::array<unsigned char, 3>{srgb8(e.x), srgb8(e.y), srgb8(e.z)};
        });
        addUnlit(ren, pd);
        // The grey scale the exposure maps: white at E = π / exposure.
        rep.maxIrradiance = kPi / rep.exposure;
        lut->SetNumberOfTableValues(256);
        for (int k = 0; k < 256; ++k) {
            const double g = double(srgb8(k / 255.0)) / 255.0;
            lut->SetTableValue(k, g, g, g, 1.0);
        }
        lut->SetTableRange(0.0, rep.maxIrradiance);
        ren->AddActor2D(scalarBar(lut, "Irradiance\n(W/m^2)", o.height));
        break;
    }
    case Mode::Validity: {
        modeName = "validity";
        auto pd = probeSpheres(probes, radius, [&](const Probe& p, const glm::dvec3&) { return stateColour(p.flags); });
        addUnlit(ren, pd);
        lut->IndexedLookupOn();
        lut->SetNumberOfTableValues(4);
        const std::array<unsigned char, 3> cols[4] = {kValidColour, kRelocatedColour, kFilledColour, kInvalidMarker};
        const char* names[4] = {"valid", "relocated", "filled", "invalid"};
        for (int k = 0; k < 4; ++k) {
            lut->SetTableValue(k, cols[k][0] / 255.0, cols[k][1] / 255.0, cols[k][2] / 255.0, 1.0);
            lut->SetAnnotation(vtkVariant(k), names[k]);
        }
        vtkNew<vtkScalarBarActor> bar = scalarBar(lut, "Probe", o.height);
        bar->SetHeight(0.3);
        ren->AddActor2D(bar);
        break;
    }
    case Mode::Levels: {
        modeName = "levels (" + std::to_string(f.levels.size() + 1) + ")";
        for (std::size_t k = 0; k <= f.levels.size(); ++k) {
            const lattice::ProbeField& l = f.level(k);
            std::vector<Probe> used;
            for (const Probe& p : latticeProbes(l))
                if (k == 0 || p.flags != 0) used.push_back(p); // a finer level's: those its refined cells use
            const double r = radius * l.layout.spacing / spacing;
            addUnlit(ren, probeSpheres(used, r, [&](const Probe& p, const glm::dvec3&) {
                return (p.flags & lattice::kProbeValid) ? kLevelColours[k] : kInvalidMarker;
            }));
        }
        lut->IndexedLookupOn();
        lut->SetNumberOfTableValues(vtkIdType(f.levels.size() + 1));
        for (std::size_t k = 0; k <= f.levels.size(); ++k) {
            const auto& c = kLevelColours[k];
            lut->SetTableValue(vtkIdType(k), c[0] / 255.0, c[1] / 255.0, c[2] / 255.0, 1.0);
            lut->SetAnnotation(vtkVariant(int(k)), (std::to_string(f.level(k).layout.spacing).substr(0, 6) + " m").c_str());
        }
        vtkNew<vtkScalarBarActor> bar = scalarBar(lut, "Level", o.height);
        bar->SetHeight(0.3);
        ren->AddActor2D(bar);
        break;
    }
    case Mode::Error: {
        std::vector<double> errs;
        for (const ErrorSample& e : o.errorPoints) errs.push_back(e.error);
        std::sort(errs.begin(), errs.end());
        const double p95 = errs[std::min(errs.size() - 1, std::size_t(std::ceil(0.95 * double(errs.size()))) - 1)];
        rep.maxIrradiance = std::max(10.0, std::ceil(100.0 * p95 / 10.0) * 10.0); // a round top, in %
        fillRamp(lut, 0.0, rep.maxIrradiance);
        lut->SetNanColor(0.25, 0.25, 0.27, 1.0);
        auto colourOf = [&](double rel) {
            double c[3];
            lut->GetColor(std::min(100.0 * rel, rep.maxIrradiance), c);
            return std::array<unsigned char, 3>{static_cast<unsigned char>(255.0 * c[0] + 0.5), static_cast<unsigned char>(255.0 * c[1] + 0.5),
                                                static_cast<unsigned char>(255.0 * c[2] + 0.5)};
        };
        std::vector<Probe> points;
        for (std::size_t k = 0; k < o.errorPoints.size(); ++k) points.push_back({k, o.errorPoints[k].position, lattice::kProbeValid});
        addUnlit(ren, probeSpheres(points, 0.7 * radius, [&](const Probe& p, const glm::dvec3&) { return colourOf(o.errorPoints[p.index].error); }));
        const ErrorSlice& sl = o.errorSlice;
        modeName = "error at " + std::to_string(points.size()) + " points" + (sl.nu > 0 ? " and a slice" : "");
        if (sl.nu > 0 && sl.nv > 0) {
            vtkNew<vtkPoints> pts;
            vtkNew<vtkCellArray> quads;
            vtkNew<vtkDoubleArray> val;
            val->SetName("relative error (%)");
            for (int j = 0; j <= sl.nv; ++j)
                for (int i = 0; i <= sl.nu; ++i) {
                    const glm::dvec3 p = sl.origin + double(i) * sl.du + double(j) * sl.dv;
                    pts->InsertNextPoint(p.x, p.y, p.z);
                }
            for (int j = 0; j < sl.nv; ++j)
                for (int i = 0; i < sl.nu; ++i) {
                    const vtkIdType a = j * (sl.nu + 1) + i;
                    const vtkIdType ids[4] = {a, a + 1, a + sl.nu + 2, a + sl.nu + 1};
                    quads->InsertNextCell(4, ids);
                    const double e = sl.error[std::size_t(j) * std::size_t(sl.nu) + std::size_t(i)];
                    val->InsertNextValue(std::isfinite(e) ? std::min(100.0 * e, rep.maxIrradiance) : std::nan(""));
                }
            vtkNew<vtkPolyData> pd;
            pd->SetPoints(pts);
            pd->SetPolys(quads);
            pd->GetCellData()->SetScalars(val);
            vtkNew<vtkPolyDataMapper> m;
            m->SetInputData(pd);
            m->SetLookupTable(lut);
            m->SetScalarRange(0.0, rep.maxIrradiance);
            m->SetColorModeToMapScalars();
            m->SetScalarModeToUseCellData();
            vtkNew<vtkActor> a;
            a->SetMapper(m);
            a->GetProperty()->LightingOff();
            ren->AddActor(a);
        }
        ren->AddActor2D(scalarBar(lut, "Relative\nerror (%)", o.height));
        break;
    }
    case Mode::Slice: {
        const char axisName[3] = {'x', 'y', 'z'};
        const int ax = o.sliceAxis;
        const double at = o.sliceAt ? *o.sliceAt : 0.5 * (lo[ax] + hi[ax]);
        modeName = std::string("slice ") + axisName[ax] + " = " + std::to_string(at).substr(0, 6) + " m";
        if (at < lo[ax] - 1e-9 || at > hi[ax] + 1e-9)
            throw InvalidArgument("viz: slice: expected a position inside the lattice along " + std::string(1, axisName[ax]) + " (" +
                                  formatNumber(lo[ax]) + " to " + formatNumber(hi[ax]) + " m), got " + formatNumber(at));
        const runtime::ProbeVolume vol(f);
        const int u = (ax + 1) % 3, v = (ax + 2) % 3;
        constexpr int kRes = 160;
        glm::dvec3 nrm(0.0);
        nrm[ax] = 1.0;
        vtkNew<vtkPoints> pts;
        vtkNew<vtkCellArray> quads;
        vtkNew<vtkDoubleArray> val;
        val->SetName("irradiance");
        double top = 0.0;
        for (int j = 0; j <= kRes; ++j)
            for (int i = 0; i <= kRes; ++i) {
                glm::dvec3 p(0.0);
                p[ax] = at;
                p[u] = lo[u] + (hi[u] - lo[u]) * i / kRes;
                p[v] = lo[v] + (hi[v] - lo[v]) * j / kRes;
                pts->InsertNextPoint(p.x, p.y, p.z);
                const double e = luminance(glm::dvec3(vol.irradiance(glm::vec3(p), glm::vec3(nrm))));
                val->InsertNextValue(e);
                top = std::max(top, e);
            }
        for (int j = 0; j < kRes; ++j)
            for (int i = 0; i < kRes; ++i) {
                const vtkIdType a = j * (kRes + 1) + i;
                const vtkIdType ids[4] = {a, a + 1, a + kRes + 2, a + kRes + 1};
                quads->InsertNextCell(4, ids);
            }
        vtkNew<vtkPolyData> pd;
        pd->SetPoints(pts);
        pd->SetPolys(quads);
        pd->GetPointData()->SetScalars(val);
        rep.maxIrradiance = top > 0.0 ? top : 1.0;
        fillRamp(lut, 0.0, rep.maxIrradiance);
        vtkNew<vtkPolyDataMapper> m;
        m->SetInputData(pd);
        m->SetLookupTable(lut);
        m->SetScalarRange(0.0, rep.maxIrradiance);
        m->SetColorModeToMapScalars();
        vtkNew<vtkActor> a;
        a->SetMapper(m);
        a->GetProperty()->LightingOff();
        ren->AddActor(a);
        ren->AddActor2D(scalarBar(lut, std::string("Irradiance\nfacing +") + axisName[ax] + "\n(W/m^2)", o.height));
        // The probes the slice cuts through, small and in their state colours.
        std::vector<Probe> near;
        for (const Probe& p : probes)
            if (std::abs(p.position[ax] - at) < 0.5 * spacing) near.push_back(p);
        addUnlit(ren, probeSpheres(near, 0.4 * radius, [&](const Probe& p, const glm::dvec3&) { return stateColour(p.flags); }));
        break;
    }
    case Mode::Gradients: {
        modeName = "gradients of the irradiance luminance";
        vtkNew<vtkPoints> pts;
        vtkNew<vtkDoubleArray> vec, mag;
        vec->SetNumberOfComponents(3);
        vec->SetName("gradient");
        mag->SetName("magnitude");
        const double dcToIrradiance = sh::clampedCosineCoefficient(0) * sh::evalBasis(0, 0, glm::dvec3(0, 0, 1)); // E = π L₀₀ Y₀₀
        double top = 0.0;
        std::vector<glm::dvec3> grads;
        std::vector<const Probe*> shown;
        for (const Probe& p : probes) {
            if (!(p.flags & lattice::kProbeValid)) continue;
            const float* g = f.gradientOf(p.index); // coefficient 0: [channel][axis]
            glm::dvec3 d(0.0);
            for (int a = 0; a < 3; ++a) d[a] = dcToIrradiance * luminance(glm::dvec3(double(g[a]), double(g[3 + a]), double(g[6 + a])));
            grads.push_back(d);
            shown.push_back(&p);
            top = std::max(top, glm::length(d));
        }
        // A few probes beside a light have gradients a hundred times the rest: arrows and
        // colours are scaled to the 90th percentile (longer arrows are capped at 0.9 spacing,
        // brighter colours saturate), so the field's structure shows.
        std::vector<double> mags;
        for (const glm::dvec3& g : grads) mags.push_back(glm::length(g));
        std::sort(mags.begin(), mags.end());
        const double p90 = mags.empty() ? 0.0 : mags[std::min(mags.size() - 1, std::size_t(0.9 * double(mags.size())))];
        rep.maxIrradiance = p90 > 0.0 ? p90 : (top > 0.0 ? top : 1.0);
        for (std::size_t k = 0; k < grads.size(); ++k) {
            pts->InsertNextPoint(shown[k]->position.x, shown[k]->position.y, shown[k]->position.z);
            glm::dvec3 d = grads[k] / rep.maxIrradiance;
            const double len = glm::length(d);
            if (len > 1.0) d /= len;
            vec->InsertNextTuple3(d.x, d.y, d.z);
            mag->InsertNextValue(glm::length(grads[k]));
        }
        vtkNew<vtkPolyData> pd;
        pd->SetPoints(pts);
        pd->GetPointData()->SetVectors(vec);
        pd->GetPointData()->SetScalars(mag);
        vtkNew<vtkArrowSource> arrow;
        arrow->SetTipResolution(12);
        arrow->SetShaftResolution(12);
        vtkNew<vtkGlyph3D> glyph;
        glyph->SetInputData(pd);
        glyph->SetSourceConnection(arrow->GetOutputPort());
        glyph->SetVectorModeToUseVector();
        glyph->SetScaleModeToScaleByVector();
        glyph->SetScaleFactor(0.9 * spacing);
        glyph->SetColorModeToColorByScalar();
        glyph->OrientOn();
        fillRamp(lut, 0.0, rep.maxIrradiance);
        vtkNew<vtkPolyDataMapper> m;
        m->SetInputConnection(glyph->GetOutputPort());
        m->SetLookupTable(lut);
        m->SetScalarRange(0.0, rep.maxIrradiance);
        vtkNew<vtkActor> a;
        a->SetMapper(m);
        ren->AddActor(a);
        ren->AddActor2D(scalarBar(lut, "|grad E|\n(W/m^2/m)\n(p90 at top)", o.height));
        // Invalid probes in the marker colour.
        std::vector<Probe> bad;
        for (const Probe& p : probes)
            if (!(p.flags & lattice::kProbeValid)) bad.push_back(p);
        addUnlit(ren, probeSpheres(bad, 0.6 * radius, [&](const Probe&, const glm::dvec3&) { return kInvalidMarker; }));
        break;
    }
    }
    vtkNew<vtkTextActor> title;
    title->SetInput(("nimbus viz: " + modeName + "\n" + std::to_string(rep.probes) + " probes, " + std::to_string(rep.invalid) + " invalid (magenta), " +
                     std::to_string(rep.relocated) + " relocated (yellow lines)")
                       .c_str());
    title->GetTextProperty()->SetFontSize(std::clamp(o.height / 34, 9, 16));
    title->GetTextProperty()->SetColor(0.9, 0.9, 0.9);
    title->GetTextProperty()->SetVerticalJustificationToTop();
    title->SetPosition(10, o.height - 8);
    ren->AddActor2D(title);

    // Camera: given, or the lattice from above one corner.
    vtkCamera* cam = ren->GetActiveCamera();
    const glm::dvec3 centre = 0.5 * (lo + hi);
    const double extent = std::max(glm::length(hi - lo), spacing);
    const Camera c = o.camera ? *o.camera : Camera{centre + extent * glm::dvec3(0.75, 0.85, 1.05), centre, 35.0};
    if (glm::length(c.eye - c.target) < 1e-9) throw InvalidArgument("viz: camera: the eye and the target coincide");
    cam->SetPosition(c.eye.x, c.eye.y, c.eye.z);
    cam->SetFocalPoint(c.target.x, c.target.y, c.target.z);
    const glm::dvec3 dir = glm::normalize(c.target - c.eye);
    cam->SetViewUp(std::abs(dir.y) > 0.99 ? 0.0 : 0.0, std::abs(dir.y) > 0.99 ? 0.0 : 1.0, std::abs(dir.y) > 0.99 ? -1.0 : 0.0);
    cam->SetViewAngle(c.fovDegrees);
    ren->ResetCameraClippingRange();

    win->Render();
    vtkNew<vtkWindowToImageFilter> grab;
    grab->SetInput(win);
    grab->SetInputBufferTypeToRGB();
    grab->ReadFrontBufferOff();
    grab->Update();
    AtomicOutput out(png);
    vtkNew<vtkPNGWriter> writer;
    const std::string tmp = out.path().string();
    writer->SetFileName(tmp.c_str());
    writer->SetInputConnection(grab->GetOutputPort());
    writer->Write();
    // A finished PNG ends with its IEND chunk; VTK does not report every failed write.
    if (writer->GetErrorCode() != 0 || fileTail(out.path(), kPngTrailer.size()) != kPngTrailer)
        throw FileError(png.string() + ": could not write the PNG (is the disk full?)");
    out.commit();
    return rep;
}

} // namespace nimbus::viz
