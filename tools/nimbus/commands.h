// Command groups of the nimbus tool. Each add*Command registers its subcommands on the app;
// the callbacks throw nimbus::Error on bad input and main() maps that to exit code 1.
#pragma once

#include <CLI/CLI.hpp>

namespace nimbus::tools {

/// `nimbus sh …`: SH projection of environment images.
void addShCommand(CLI::App& app);
/// `nimbus scene …`: validate scenes, probe the light at a point.
void addSceneCommand(CLI::App& app);
/// `nimbus bake`: the probe bake.
void addBakeCommand(CLI::App& app);
/// `nimbus sample`: sample a probe file with the runtime library.
void addSampleCommand(CLI::App& app);
/// `nimbus cloud …`: cloud PRT precompute and render.
void addCloudCommand(CLI::App& app);

} // namespace nimbus::tools
