// nimbus::export: the .vdb export reads back with OpenVDB and the .vtp with VTK, with the
// values of the field.
#include "bake_fixture.h"
#include "probe_builders.h"
#include "scene_builders.h"
#include "test_data.h"

#include <nimbus/bake/bake.h>
#include <nimbus/core/constants.h>
#include <nimbus/export/export.h>

#include <gtest/gtest.h>
#include <openvdb/openvdb.h>
#include <vtkFloatArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPolyData.h>
#include <vtkUnsignedCharArray.h>
#include <vtkXMLPolyDataReader.h>

#include <filesystem>

using namespace nimbus;

// The .vdb export reads back with OpenVDB and the .vtp with VTK, with the same values.
TEST(Export, ReadsBackWithTheSameValues) {
    const scene::Scene s = test::furnace(0.5, 1.0);
    const scene::RayTracer t(s);
    bake::BakeOptions o = test::bakeOptions(0.5, 8, 80); // run to the tolerance: E = π/(1 − ρ)
    o.tolerance = 2e-4;
    o.gradients = bake::GradientKind::Lattice;
    o.measuredGradients = false; // every probe's gradient is exported
    const lattice::ProbeField f = test::bakeField(t, o);
    const auto dir = test::scratchDir("bake-export");
    exporter::writeVdb(dir / "f.vdb", f);
    exporter::writeVtk(dir / "f.vtp", f);
    openvdb::initialize();
    openvdb::io::File file((dir / "f.vdb").string());
    file.open();
    auto sh0 = openvdb::gridPtrCast<openvdb::Vec3SGrid>(file.readGrid("sh_00"));
    auto sh3 = openvdb::gridPtrCast<openvdb::Vec3SGrid>(file.readGrid("sh_03"));
    auto valid = openvdb::gridPtrCast<openvdb::FloatGrid>(file.readGrid("valid"));
    ASSERT_TRUE(sh0 && sh3 && valid);
    EXPECT_TRUE(file.readGrid("sh_00_ddx") != nullptr);
    file.close();
    EXPECT_DOUBLE_EQ(sh0->voxelSize()[0], f.layout.spacing);
    vtkNew<vtkXMLPolyDataReader> reader;
    reader->SetFileName((dir / "f.vtp").string().c_str());
    reader->Update();
    vtkPolyData* poly = reader->GetOutput();
    auto* vsh0 = vtkFloatArray::SafeDownCast(poly->GetPointData()->GetArray("sh_00"));
    auto* virr = vtkFloatArray::SafeDownCast(poly->GetPointData()->GetArray("irradiance_+Y"));
    auto* vvalid = vtkUnsignedCharArray::SafeDownCast(poly->GetPointData()->GetArray("valid"));
    ASSERT_TRUE(vsh0 && virr && vvalid);
    ASSERT_NE(poly->GetPointData()->GetArray("sh_00_gradient"), nullptr);
    vtkIdType id = 0;
    for (std::size_t i = 0; i < f.probeCapacity(); ++i) {
        if (!f.inLattice(i)) continue;
        const glm::ivec3 p = f.probeCoord(i);
        const openvdb::Coord c(p.x, p.y, p.z);
        EXPECT_EQ(sh0->tree().getValue(c)[0], f.shOf(i)[0]);
        EXPECT_EQ(sh3->tree().getValue(c)[2], f.shOf(i)[3 * 3 + 2]);
        EXPECT_EQ(valid->tree().getValue(c), 1.0f);
        EXPECT_EQ(float(vsh0->GetComponent(id, 1)), f.shOf(i)[1]);
        double pos[3];
        poly->GetPoint(id, pos);
        EXPECT_NEAR(pos[0], f.layout.position(p).x, 1e-6);
        EXPECT_EQ(vvalid->GetValue(id), 1);
        // Irradiance along +Y of a converged furnace probe: π / (1 − ρ) (the bake lands within
        // 0.02% of it, Bake.FurnaceConvergesToClosedForm; 0.01 is 0.16%).
        EXPECT_NEAR(virr->GetComponent(id, 0), kPi / (1.0 - 0.5), 0.01);
        ++id;
    }
    EXPECT_EQ(id, poly->GetNumberOfPoints());
    std::filesystem::remove_all(dir);
}


// A field with light layers exports each runtime light's visibility, and with them its
// shadow-edge distance: FloatGrids and point arrays named "visibility_<light>" and
// "edge_distance_<light>", value for value.
TEST(Export, LightLayersAreExported) {
    lattice::ProbeField f = test::syntheticField(2, {6, 5, 4}, 9);
    test::addRuntimeLights(f, 4);
    test::addEdgeDistances(f, 5);
    const auto dir = test::scratchDir("export-layers");
    exporter::writeVdb(dir / "f.vdb", f);
    exporter::writeVtk(dir / "f.vtp", f);
    openvdb::initialize();
    openvdb::io::File file((dir / "f.vdb").string());
    file.open();
    auto lamp = openvdb::gridPtrCast<openvdb::FloatGrid>(file.readGrid("visibility_lamp"));
    auto sun = openvdb::gridPtrCast<openvdb::FloatGrid>(file.readGrid("visibility_sun"));
    auto sunEdge = openvdb::gridPtrCast<openvdb::FloatGrid>(file.readGrid("edge_distance_sun"));
    file.close();
    ASSERT_TRUE(lamp && sun && sunEdge);
    vtkNew<vtkXMLPolyDataReader> reader;
    reader->SetFileName((dir / "f.vtp").string().c_str());
    reader->Update();
    auto* spot = vtkFloatArray::SafeDownCast(reader->GetOutput()->GetPointData()->GetArray("visibility_spot"));
    auto* spotEdge = vtkFloatArray::SafeDownCast(reader->GetOutput()->GetPointData()->GetArray("edge_distance_spot"));
    ASSERT_NE(spot, nullptr);
    ASSERT_NE(spotEdge, nullptr);
    vtkIdType id = 0;
    for (std::size_t i = 0; i < f.probeCapacity(); ++i) {
        if (!f.inLattice(i)) continue;
        const glm::ivec3 p = f.probeCoord(i);
        EXPECT_EQ(lamp->tree().getValue(openvdb::Coord(p.x, p.y, p.z)), f.visibilityOf(i)[0]);
        EXPECT_EQ(sun->tree().getValue(openvdb::Coord(p.x, p.y, p.z)), f.visibilityOf(i)[2]);
        EXPECT_EQ(float(spot->GetValue(id)), f.visibilityOf(i)[1]);
        EXPECT_EQ(sunEdge->tree().getValue(openvdb::Coord(p.x, p.y, p.z)), f.edgeDistanceOf(i)[2]);
        EXPECT_EQ(float(spotEdge->GetValue(id)), f.edgeDistanceOf(i)[1]);
        ++id;
    }
    EXPECT_EQ(id, reader->GetOutput()->GetNumberOfPoints());
    std::filesystem::remove_all(dir);
}
