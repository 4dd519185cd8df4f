/* nimbus_runtime.h — the runtime library's C API, for engines and bindings (C, C#, Rust).
 *
 * A C99 view of nimbus::runtime::ProbeVolume (nimbus/runtime/probe_volume.h, docs/runtime.md):
 * an opaque volume loaded from a .nprobe file or from bytes in memory, sampled for irradiance
 * [W/m²] and radiance SH at world-space positions [m] with normals. No function throws or
 * aborts: those that can fail return NULL or a non-zero code, and nimbus_last_error() gives the
 * message the C++ API would have thrown (a nimbus::Error's text: the file, the field, what was
 * expected), per thread.
 *
 *     nimbus_volume* v = nimbus_volume_load("level.nprobe");
 *     if (!v) { fprintf(stderr, "%s\n", nimbus_last_error()); return 1; }
 *     nimbus_sample_options o;
 *     nimbus_sample_options_default(&o);
 *     float p[3] = {1, 1, 1}, n[3] = {0, 1, 0}, e[3];
 *     nimbus_volume_irradiance(v, p, n, &o, e);
 *     nimbus_volume_free(v);
 *
 * Thread-safety: queries on one volume may run on many threads at once; nimbus_volume_free
 * and nimbus_volume_set_fallback must not run concurrently with queries on the same volume.
 */
#ifndef NIMBUS_RUNTIME_H
#define NIMBUS_RUNTIME_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct nimbus_volume nimbus_volume;

/* Outside the lattice: positions clamp to it, or fade to the fallback SH. */
enum { NIMBUS_OUTSIDE_CLAMP = 0, NIMBUS_OUTSIDE_FADE = 1 };
/* With runtime lights: the probes' SH plus the lights' direct light, or the SH alone. */
enum { NIMBUS_LAYER_TOTAL = 0, NIMBUS_LAYER_BAKED = 1 };

typedef struct nimbus_sample_options {
    int gradients;       /* extrapolate along per-probe gradients when the file has them (default 1) */
    int leak_aware;      /* visibility and normal weights (default 1) */
    int outside;         /* NIMBUS_OUTSIDE_CLAMP (default) or NIMBUS_OUTSIDE_FADE */
    float fade_distance; /* [m] with NIMBUS_OUTSIDE_FADE (default 1) */
    int layer;           /* NIMBUS_LAYER_TOTAL (default) or NIMBUS_LAYER_BAKED */
} nimbus_sample_options;

/* The C++ API's defaults (nimbus::runtime::SampleOptions). */
void nimbus_sample_options_default(nimbus_sample_options* options);

/* A volume from a .nprobe file, fully validated; NULL on error (nimbus_last_error()). */
nimbus_volume* nimbus_volume_load(const char* path);
/* The same from `size` bytes of a .nprobe file in memory (a pak file's entry); `name` is used
 * in messages (may be NULL). The bytes are not kept. */
nimbus_volume* nimbus_volume_load_memory(const void* data, size_t size, const char* name);
/* Frees a volume (NULL is a no-op). */
void nimbus_volume_free(nimbus_volume* volume);

/* The SH order (coefficients per colour channel: order²) and the runtime lights' count. */
int nimbus_volume_order(const nimbus_volume* volume);
size_t nimbus_volume_runtime_light_count(const nimbus_volume* volume);
/* Memory the volume holds [bytes]. */
size_t nimbus_volume_bytes(const nimbus_volume* volume);

/* Irradiance [W/m²] at `position` with `normal` (need not be unit; zero means +Y) into
 * `rgb`. Returns 0, or non-zero for a NULL argument. `options` may be NULL (the defaults). */
int nimbus_volume_irradiance(const nimbus_volume* volume, const float position[3], const float normal[3],
                             const nimbus_sample_options* options, float rgb[3]);
/* The same for `count` points as structure-of-arrays (the fast path). */
int nimbus_volume_irradiance_batch(const nimbus_volume* volume, size_t count, const float* px, const float* py, const float* pz,
                                   const float* nx, const float* ny, const float* nz, const nimbus_sample_options* options,
                                   float* r, float* g, float* b);
/* Fog lit by the probes: what a medium of Henyey-Greenstein asymmetry `g` (-1 < g < 1) at
 * each of `count` points scatters towards the eye, per unit scattering coefficient
 * [W m^-2 sr^-1], for view rays of directions (vx, vy, vz) (eye -> point, not zero), into
 * r, g_out, b (ProbeVolume::inScatteringBatch). Non-zero for a NULL argument or a bad g or
 * direction (nimbus_last_error()). */
int nimbus_volume_in_scattering_batch(const nimbus_volume* volume, size_t count, const float* px, const float* py, const float* pz,
                                      const float* vx, const float* vy, const float* vz, float g, const nimbus_sample_options* options,
                                      float* r, float* g_out, float* b);
/* The same in a medium that is not thin for the runtime lights (a fog's own shadow): light
 * l's term at point i times light_transmittance[l * count + i], its transmittance through the
 * medium towards the light (nimbus_volume_runtime_light_count() x count floats, light-major;
 * NULL: none, as nimbus_volume_in_scattering_batch). */
int nimbus_volume_in_scattering_batch_shadowed(const nimbus_volume* volume, size_t count, const float* px, const float* py, const float* pz,
                                               const float* vx, const float* vy, const float* vz, float g, const nimbus_sample_options* options,
                                               const float* light_transmittance, float* r, float* g_out, float* b);
/* The interpolated radiance SH at a point: order² RGB triples into `sh` (room for `floats`,
 * at least 3·order²). Returns non-zero when it is too small. */
int nimbus_volume_radiance_sh(const nimbus_volume* volume, const float position[3], const float normal[3],
                              const nimbus_sample_options* options, float* sh, size_t floats);
/* Each runtime light's visibility in [0, 1] at a point (room for `count` floats, at least
 * nimbus_volume_runtime_light_count()). */
int nimbus_volume_light_visibility(const nimbus_volume* volume, const float position[3], const float normal[3],
                                   const nimbus_sample_options* options, float* visibility, size_t count);
/* The fallback ambient radiance SH for NIMBUS_OUTSIDE_FADE: order² RGB triples (3·order² floats). */
int nimbus_volume_set_fallback(nimbus_volume* volume, const float* sh, size_t floats);

/* The message of this thread's last failed call ("" when none failed). Valid until this
 * thread's next call into the library. */
const char* nimbus_last_error(void);

/* Where the probe data's memory comes from (nimbus/core/allocator.h): every array of a loaded
 * volume, and the file it is read from, is allocated with allocate(bytes, alignment, user) and
 * released with deallocate(memory, bytes, alignment, user); both NULL restores malloc's
 * equivalent (operator new). allocate returning NULL fails the load ("out of memory"). Call it
 * before the first load: it is refused (non-zero, nimbus_last_error()) while memory from the
 * current functions is held, as each block goes back to the functions that gave it, and must
 * not run while another thread loads or frees a volume. */
int nimbus_set_allocator(void* (*allocate)(size_t bytes, size_t alignment, void* user),
                         void (*deallocate)(void* memory, size_t bytes, size_t alignment, void* user), void* user);
/* Bytes of probe data held now (from the allocator set, or the default one). */
size_t nimbus_held_bytes(void);

/* The batch kernel (runtime::setBatchLanes, batchLanes, batchKernelIsa): its block width, 0
 * for the widest the CPU runs (16 lanes with AVX-512) or 8 for 8-lane blocks; the width it
 * runs at; and the instruction set of the copy this CPU runs ("x86-64-v4", "x86-64-v3",
 * "x86-64", "aarch64", "generic" or "scalar"; a static string). */
void nimbus_set_batch_lanes(int lanes);
int nimbus_batch_lanes(void);
const char* nimbus_batch_kernel_isa(void);

#ifdef __cplusplus
}
#endif

#endif /* NIMBUS_RUNTIME_H */
