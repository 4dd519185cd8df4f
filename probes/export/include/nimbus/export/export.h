// nimbus/export/export.h — a baked probe field as OpenVDB grids and as a VTK file.
//
// OpenVDB (.vdb, opens in Houdini and Blender): one Vec3SGrid per SH coefficient, named
// "sh_<i>" with i the coefficient index l(l+1)+m in two digits, "sh_00" (values r, g, b); with gradients, three more
// per coefficient, "sh_<i>_ddx", "_ddy", "_ddz" (per metre); a FloatGrid "valid" (1 valid,
// 0.5 filled by dilation, 0 invalid) and an Int32Grid "flags" (the ProbeFlags bits). Voxel
// (i, j, k) is probe (i, j, k): the transform has voxel size = spacing and places voxel
// centres at origin + spacing·(i, j, k). Grid metadata carries the order, the units and the
// bake parameters. A field with runtime lights adds a FloatGrid "visibility_<light name>" per
// light (the per-probe visibility in [0, 1]; nimbus/lattice/runtime_light.h), and with
// shadow-edge distances (version 7 files) "edge_distance_<light name>" [m]. The grids hold
// level 0 only: a VDB grid has one voxel size (the finer levels are in the .vtp).
//
// VTK (.vtp, XML poly data, opens in ParaView): one vertex per baked probe at its capture
// position, every level's (level 0 first; a finer level's probes its refined cells use), with
// point arrays "level" (0, 1, …), "refined" (0/1: the probe's cell belongs to its level),
// "valid", "relocated", "filled" (0/1), "capture_offset" (m),
// "sh_<i>" (RGB), "irradiance_+X" … "irradiance_-Z" (W/m², RGB) and, with gradients,
// "sh_<i>_gradient" (9 components: d/dx, d/dy, d/dz of r, then g, then b; zeros in finer
// levels, which have none); with runtime
// lights, "visibility_<light name>" per light (and "edge_distance_<light name>" [m] with the
// shadow-edge distances). The SH and irradiance arrays are the baked
// layer (without the runtime lights' direct light).
//
// Both writes are atomic. Thread-safety: call from one thread per file.
#pragma once

#include <nimbus/lattice/probe_field.h>

#include <filesystem>

namespace nimbus::exporter {

void writeVdb(const std::filesystem::path& path, const lattice::ProbeField& field);
void writeVtk(const std::filesystem::path& path, const lattice::ProbeField& field);

} // namespace nimbus::exporter
