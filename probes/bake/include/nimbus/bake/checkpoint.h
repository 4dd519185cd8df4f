// nimbus/bake/checkpoint.h — the radiosity passes' state on disk, so that a bake killed
// between passes resumes where it stopped (BakeOptions::checkpoint; docs/distributed.md,
// "Checkpoints").
//
// After every pass the bake writes what the next pass starts from, atomically (AtomicOutput:
// a crash mid-write leaves the previous checkpoint): per probe of level 0 its pass-0 results
// (flags, relocation offset, leak statistics, light visibility and shadow-edge distances, sky
// layer, the directly seen lights' SH), the last pass's SH, and pass 0's rays (the measured
// cost the ranks divide the later passes by); and the passes' reports, so that the residual
// history, and with it the stopping rule, go on as if uninterrupted. The gather field is
// rebuilt from it (it is a function of it), and the bounce passes' hit replay or light cache
// is recorded again by the first pass after the resume: both give the same bits as the ones
// the killed process held, so the resumed bake's outputs are byte-identical to an
// uninterrupted one's, on any number of ranks and threads (tests/cli/checkpoint_test.cpp).
//
// A checkpoint belongs to one bake: its file is named by the hash of a key made of every
// option that shapes the passes, the lattice (layout and allocated bricks) and the caller's
// BakeOptions::checkpointKey (the command line gives its binary's and the scene's hashes);
// the later stages' files by a key that adds every option shaping them (stageKey), and none
// are kept under a time budget, whose refinement depends on the clock.
// Another bake in the same folder writes a file of its own; a file whose key differs from its
// name's is refused, as is a corrupted one (FileError naming the file and the field).
//
// The later stages whose work is shared among ranks (the gradients' keep measure, each finer
// level's captures, the error estimate's reference paths; nimbus/bake/distribution.h) are kept
// too, each in a file of its own once it is done (CheckpointStages): a resume reads them back
// and reruns only the serial steps between them, which are functions of them.
//
// File format (.nckpt, little-endian, nimbus/core/binary_io.h): "NIMBUSCK", u32 version (1),
// u64 key length and the key's bytes, u32 order, u64 probe slots, u64 level-0 probes, u32
// runtime lights, u8 has-edge-distances, u8 has-sky, u32 pass count, per pass {i32 pass, f64
// seconds, u64 rays, f64 residual}, u8 converged; then per level-0 probe in slot order {u8
// flags, 3 f32 offset, 2·kDistanceBins f32 distances, n² RGB f64 direct lights, n² RGB f64
// last pass, lights × f32 visibility, [lights × f32 edge distances], [3n² f32 sky], u64 pass-0
// rays}; an FNV-1a 64 checksum of everything before it. A stage's file (bake-<hash>-<stage>.nckpt):
// "NIMBUSCS", u32 version (1), u64 key length and key, u64 stage-name length and name, u64
// result length and the results (the stage's items packed in order), the checksum.
//
// Thread-safety: call from the bake's own thread (a distributed load is collective).
#pragma once

#include <nimbus/bake/capture_pass.h>
#include <nimbus/bake/options.h>
#include <nimbus/lattice/probe_field.h>

#include <filesystem>
#include <string>
#include <vector>

namespace nimbus::bake {

/// What a checkpoint restores besides the field and the radiosity state.
struct CheckpointProgress {
    std::vector<PassReport> passes; ///< every pass done, in order
    bool converged = false;         ///< the last of them met the stopping rule
};

/// The key of the bake with resolved options `o` over the allocated `field` (every option
/// that shapes the passes, the lattice, BakeOptions::checkpointKey).
std::string checkpointKey(const BakeOptions& o, const lattice::ProbeField& field);
/// The key of its later stages: `passKey` and every option that shapes them (the finer
/// levels and their budgets, the gradients, the error points), so that a stage is read back
/// only into the bake that chose the same items.
std::string stageKey(const BakeOptions& o, const std::string& passKey);
/// Where that bake's checkpoint lives in BakeOptions::checkpoint: bake-<16 hex digits>.nckpt.
std::filesystem::path checkpointPath(const std::filesystem::path& dir, const std::string& key);

/// Writes the state after the passes in `progress` (rank 0 alone writes; the others return).
/// Creates the folder when missing. FileError naming the file when it cannot be written.
void saveCheckpoint(const CaptureContext& ctx, const std::filesystem::path& path, const std::string& key, const lattice::ProbeField& field,
                    const RadiosityState& state, const CheckpointProgress& progress);

/// Restores the state saved at `path` into `field` and `state` (the gather rebuilt) when the
/// file exists and returns true; false, with nothing changed, when there is none. On several
/// ranks rank 0 reads it and every rank receives it (no shared file system needed), and every
/// rank throws the same FileError when it is corrupted or another bake's.
bool loadCheckpoint(const CaptureContext& ctx, const std::filesystem::path& path, const std::string& key, lattice::ProbeField& field,
                    RadiosityState& state, CheckpointProgress& progress);

/// The finished stages of one bake, one file each beside its pass checkpoint.
class CheckpointStages final : public StageStore {
public:
    /// `dir` and `key` as for saveCheckpoint; `d` may be null (one process).
    CheckpointStages(std::filesystem::path dir, std::string key, Distribution* d)
        : mDir(std::move(dir)), mKey(std::move(key)), mDistribution(d) {}
    std::vector<std::uint8_t> load(const std::string& stage) override;
    void save(const std::string& stage, const std::vector<std::uint8_t>& results) override;
    /// The file of `stage`.
    std::filesystem::path path(const std::string& stage) const;

private:
    std::filesystem::path mDir;
    std::string mKey;
    Distribution* mDistribution;
};

} // namespace nimbus::bake
