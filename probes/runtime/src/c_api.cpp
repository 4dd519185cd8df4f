// The runtime's C API (nimbus_runtime.h) over ProbeVolume: every failure becomes a return code
// and this thread's last error. Loading goes through the exception-free loaders and every
// argument is checked here before ProbeVolume sees it, so the API keeps its promise when the
// runtime is built without exceptions; with them, whatever is still thrown (running out of
// memory) stops here too.
#include <nimbus_runtime.h>

#include <nimbus/core/allocator.h>
#include <nimbus/core/error.h>
#include <nimbus/runtime/probe_volume.h>

#include <cmath>
#include <cstdint>
#include <exception>
#include <new>
#include <span>
#include <string>
#include <vector>

struct nimbus_volume {
    nimbus::runtime::ProbeVolume volume;
};

namespace {

thread_local std::string tLastError;

void setError(const char* what) noexcept {
#if NIMBUS_EXCEPTIONS
    try {
        tLastError = what;
    } catch (...) { // no room for the message
        tLastError.clear();
    }
#else
    tLastError = what;
#endif
}

// Runs `f`; with exceptions, one thrown becomes `failed` and this thread's last error.
template <class R, class F>
R guarded(R failed, F&& f) noexcept {
    tLastError.clear();
#if NIMBUS_EXCEPTIONS
    try {
        return f();
    } catch (const std::bad_alloc&) {
        setError("nimbus: out of memory");
    } catch (const std::exception& e) {
        setError(e.what());
    } catch (...) {
        setError("nimbus: an unknown error");
    }
    return failed;
#else
    (void)failed;
    return f();
#endif
}

// The volume a loader gave, or NULL and its message as the last error.
nimbus_volume* adopt(nimbus::runtime::LoadResult loaded) {
    if (!loaded) {
        setError(loaded.error.c_str());
        return nullptr;
    }
    return new nimbus_volume{std::move(*loaded.volume)};
}

nimbus::runtime::SampleOptions optionsOf(const nimbus_sample_options* o) {
    nimbus::runtime::SampleOptions s;
    if (!o) return s;
    s.gradients = o->gradients != 0;
    s.leakAware = o->leak_aware != 0;
    s.outside = o->outside == NIMBUS_OUTSIDE_FADE ? nimbus::runtime::Outside::Fade : nimbus::runtime::Outside::Clamp;
    s.fadeDistance = o->fade_distance;
    s.layer = o->layer == NIMBUS_LAYER_BAKED ? nimbus::runtime::Layer::Baked : nimbus::runtime::Layer::Total;
    return s;
}

int nullArgument(const char* function) {
    setError((std::string(function) + ": a NULL argument").c_str());
    return 1;
}

// The fog batch of both entries; `lightT` may be NULL (no volumetric shadow).
int inScatteringBatch(const char* who, const nimbus_volume* volume, size_t count, const float* px, const float* py, const float* pz, const float* vx,
                      const float* vy, const float* vz, float g, const nimbus_sample_options* options, const float* lightT, float* r, float* g_out,
                      float* b) {
    if (!volume || (count > 0 && (!px || !py || !pz || !vx || !vy || !vz || !r || !g_out || !b))) return nullArgument(who);
    // Checked here, so that a build without exceptions returns the error instead of stopping.
    if (!(g > -1.0f && g < 1.0f)) {
        setError((std::string(who) + ": g: expected -1 < g < 1").c_str());
        return 1;
    }
    for (size_t i = 0; i < count; ++i) {
        const float len2 = vx[i] * vx[i] + vy[i] * vy[i] + vz[i] * vz[i];
        if (!(len2 > 0.0f) || !std::isfinite(len2)) {
            setError((std::string(who) + ": view direction " + std::to_string(i) + ": expected a finite non-zero direction").c_str());
            return 1;
        }
    }
    return guarded(1, [&] {
        using In = std::span<const float>;
        using Out = std::span<float>;
        const std::size_t lights = volume->volume.runtimeLights().size();
        if (lightT)
            volume->volume.inScatteringBatch(In(px, count), In(py, count), In(pz, count), In(vx, count), In(vy, count), In(vz, count), g,
                                             Out(r, count), Out(g_out, count), Out(b, count), In(lightT, lights * count), optionsOf(options));
        else
            volume->volume.inScatteringBatch(In(px, count), In(py, count), In(pz, count), In(vx, count), In(vy, count), In(vz, count), g,
                                             Out(r, count), Out(g_out, count), Out(b, count), optionsOf(options));
        return 0;
    });
}

} // namespace

extern "C" {

void nimbus_sample_options_default(nimbus_sample_options* options) {
    if (!options) return;
    const nimbus::runtime::SampleOptions s;
    options->gradients = s.gradients;
    options->leak_aware = s.leakAware;
    options->outside = s.outside == nimbus::runtime::Outside::Fade ? NIMBUS_OUTSIDE_FADE : NIMBUS_OUTSIDE_CLAMP;
    options->fade_distance = s.fadeDistance;
    options->layer = s.layer == nimbus::runtime::Layer::Baked ? NIMBUS_LAYER_BAKED : NIMBUS_LAYER_TOTAL;
}

nimbus_volume* nimbus_volume_load(const char* path) {
    if (!path) return nullArgument("nimbus_volume_load"), nullptr;
    return guarded<nimbus_volume*>(nullptr, [&] { return adopt(nimbus::runtime::ProbeVolume::tryLoad(path)); });
}

nimbus_volume* nimbus_volume_load_memory(const void* data, size_t size, const char* name) {
    if (!data && size > 0) return nullArgument("nimbus_volume_load_memory"), nullptr;
    return guarded<nimbus_volume*>(nullptr, [&] {
        const std::span<const std::uint8_t> bytes(static_cast<const std::uint8_t*>(data), size);
        return adopt(nimbus::runtime::ProbeVolume::tryFromBytes(bytes, name ? name : "probe data"));
    });
}

void nimbus_volume_free(nimbus_volume* volume) { delete volume; }

int nimbus_volume_order(const nimbus_volume* volume) { return volume ? volume->volume.order() : 0; }

size_t nimbus_volume_runtime_light_count(const nimbus_volume* volume) { return volume ? volume->volume.runtimeLights().size() : 0; }

size_t nimbus_volume_bytes(const nimbus_volume* volume) { return volume ? volume->volume.bytes() : 0; }

int nimbus_volume_irradiance(const nimbus_volume* volume, const float position[3], const float normal[3],
                             const nimbus_sample_options* options, float rgb[3]) {
    if (!volume || !position || !normal || !rgb) return nullArgument("nimbus_volume_irradiance");
    return guarded(1, [&] {
        const glm::vec3 e = volume->volume.irradiance({position[0], position[1], position[2]}, {normal[0], normal[1], normal[2]}, optionsOf(options));
        rgb[0] = e.r, rgb[1] = e.g, rgb[2] = e.b;
        return 0;
    });
}

int nimbus_volume_irradiance_batch(const nimbus_volume* volume, size_t count, const float* px, const float* py, const float* pz,
                                   const float* nx, const float* ny, const float* nz, const nimbus_sample_options* options,
                                   float* r, float* g, float* b) {
    if (!volume || (count > 0 && (!px || !py || !pz || !nx || !ny || !nz || !r || !g || !b)))
        return nullArgument("nimbus_volume_irradiance_batch");
    return guarded(1, [&] {
        using In = std::span<const float>;
        using Out = std::span<float>;
        volume->volume.irradianceBatch(In(px, count), In(py, count), In(pz, count), In(nx, count), In(ny, count), In(nz, count),
                                       Out(r, count), Out(g, count), Out(b, count), optionsOf(options));
        return 0;
    });
}

int nimbus_volume_in_scattering_batch(const nimbus_volume* volume, size_t count, const float* px, const float* py, const float* pz,
                                      const float* vx, const float* vy, const float* vz, float g, const nimbus_sample_options* options,
                                      float* r, float* g_out, float* b) {
    return inScatteringBatch("nimbus_volume_in_scattering_batch", volume, count, px, py, pz, vx, vy, vz, g, options, nullptr, r, g_out, b);
}

int nimbus_volume_in_scattering_batch_shadowed(const nimbus_volume* volume, size_t count, const float* px, const float* py, const float* pz,
                                               const float* vx, const float* vy, const float* vz, float g, const nimbus_sample_options* options,
                                               const float* light_transmittance, float* r, float* g_out, float* b) {
    return inScatteringBatch("nimbus_volume_in_scattering_batch_shadowed", volume, count, px, py, pz, vx, vy, vz, g, options, light_transmittance,
                             r, g_out, b);
}

int nimbus_volume_radiance_sh(const nimbus_volume* volume, const float position[3], const float normal[3],
                              const nimbus_sample_options* options, float* sh, size_t floats) {
    if (!volume || !position || !normal || !sh) return nullArgument("nimbus_volume_radiance_sh");
    const std::size_t n = std::size_t(volume->volume.order()) * std::size_t(volume->volume.order());
    if (floats < 3 * n) {
        setError(("nimbus_volume_radiance_sh: sh: expected room for " + std::to_string(3 * n) + " floats, got " + std::to_string(floats)).c_str());
        return 1;
    }
    return guarded(1, [&] {
        std::vector<glm::vec3> out(n);
        volume->volume.radianceSH({position[0], position[1], position[2]}, {normal[0], normal[1], normal[2]}, optionsOf(options), out);
        for (std::size_t k = 0; k < n; ++k)
            for (int c = 0; c < 3; ++c) sh[3 * k + std::size_t(c)] = out[k][c];
        return 0;
    });
}

int nimbus_volume_light_visibility(const nimbus_volume* volume, const float position[3], const float normal[3],
                                   const nimbus_sample_options* options, float* visibility, size_t count) {
    if (!volume || !position || !normal || (!visibility && count > 0)) return nullArgument("nimbus_volume_light_visibility");
    const std::size_t lights = volume->volume.runtimeLights().size();
    if (count < lights) {
        setError(("nimbus_volume_light_visibility: visibility: expected room for " + std::to_string(lights) + " lights, got " + std::to_string(count)).c_str());
        return 1;
    }
    return guarded(1, [&] {
        volume->volume.lightVisibility({position[0], position[1], position[2]}, {normal[0], normal[1], normal[2]}, optionsOf(options),
                                       std::span<float>(visibility, count));
        return 0;
    });
}

int nimbus_volume_set_fallback(nimbus_volume* volume, const float* sh, size_t floats) {
    if (!volume || (!sh && floats > 0)) return nullArgument("nimbus_volume_set_fallback");
    const std::size_t want = 3 * std::size_t(volume->volume.order()) * std::size_t(volume->volume.order());
    if (floats != want) {
        setError(("nimbus_volume_set_fallback: sh: expected " + std::to_string(want) + " floats (order² RGB triples), got " + std::to_string(floats)).c_str());
        return 1;
    }
    return guarded(1, [&] {
        std::vector<glm::vec3> v(floats / 3);
        for (std::size_t k = 0; k < v.size(); ++k) v[k] = {sh[3 * k], sh[3 * k + 1], sh[3 * k + 2]};
        volume->volume.setFallback(std::move(v));
        return 0;
    });
}

const char* nimbus_last_error(void) { return tLastError.c_str(); }

int nimbus_set_allocator(void* (*allocate)(size_t, size_t, void*), void (*deallocate)(void*, size_t, size_t, void*), void* user) {
    tLastError.clear();
    if ((allocate == nullptr) != (deallocate == nullptr)) {
        setError("nimbus_set_allocator: expected both functions, or neither (the default allocator)");
        return 1;
    }
    if (!nimbus::setAllocator({allocate, deallocate, user})) {
        setError(("nimbus_set_allocator: refused while " + std::to_string(nimbus::heldBytes()) +
                  " bytes from the current allocator are held (free every volume first)").c_str());
        return 1;
    }
    return 0;
}

size_t nimbus_held_bytes(void) { return nimbus::heldBytes(); }

void nimbus_set_batch_lanes(int lanes) { nimbus::runtime::setBatchLanes(lanes); }

int nimbus_batch_lanes(void) { return nimbus::runtime::batchLanes(); }

const char* nimbus_batch_kernel_isa(void) { return nimbus::runtime::batchKernelIsa(); }

} // extern "C"
