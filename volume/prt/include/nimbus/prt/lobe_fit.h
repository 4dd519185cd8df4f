// nimbus/prt/lobe_fit.h — fitting each vertex's transfer with zonal lobes (LDPRT; the
// convention and the shading: nimbus/prt/lobes.h). Part of the precompute (nimbus::prt).
#pragma once

#include <nimbus/prt/lobes.h>

namespace nimbus::prt {

struct LobeFitReport {
    /// Per vertex with a transfer: ‖T − T_fit‖ / ‖T‖ over its coefficients (luminance).
    double meanError = 0.0, p95Error = 0.0, maxError = 0.0;
    double seconds = 0.0;
};

/// Fits `lobes` (1 to kMaxLobes) zonal lobes to each vertex's transfer: greedily, each axis
/// the best of 256 directions on the sphere for what the lobes before it left, refined by a
/// local search, then every lobe's coefficients solved together by least squares per band and
/// channel. Deterministic; parallel over vertices. Throws InvalidArgument for a lobe count out
/// of range or a field whose sizes disagree.
LobeTransfer fitLobes(const TransferField& field, int lobes, LobeFitReport* report = nullptr);

} // namespace nimbus::prt
