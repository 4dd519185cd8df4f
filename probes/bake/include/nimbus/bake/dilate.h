// nimbus/bake/dilate.h — stage: fill invalid probes from their neighbours.
#pragma once

#include <nimbus/lattice/probe_field.h>

#include <cstddef>
#include <vector>

namespace nimbus::bake {

/// An invalid probe of `probes` takes the mean SH of its valid (or already filled)
/// 6-neighbours and is flagged kProbeFilled; rounds repeat until nothing changes. Each round
/// reads the previous round's state, so the order of `probes` does not matter. Clears the
/// filled flag of `probes` first. Returns the number of probes filled.
std::size_t dilate(lattice::ProbeField& field, const std::vector<std::size_t>& probes);

} // namespace nimbus::bake
