/* The runtime's C API (nimbus_runtime.h) from a C99 consumer: a volume loaded from a path and
 * from memory samples the same bits; the batch equals single queries; every failure returns a
 * code or NULL and leaves a message naming what was wrong; the probe data's memory comes
 * from the allocator set. Usage: c_api_test FILE.nprobe
 * (a valid file: the fuzz seed corpus's first). Exits 0 when every check passes. */
#include <nimbus_runtime.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int failures = 0;

#define CHECK(cond, ...)                                   \
    do {                                                   \
        if (!(cond)) {                                     \
            fprintf(stderr, "c_api_test:%d: %s: ", __LINE__, #cond); \
            fprintf(stderr, __VA_ARGS__);                  \
            fprintf(stderr, "\n");                         \
            ++failures;                                    \
        }                                                  \
    } while (0)

/* A counting allocator over malloc, as an engine's would be (malloc's alignment suffices for
 * the probe data's, at most 8; a larger one is refused). */
typedef struct { size_t held, blocks; } Counter;
static void* countedAllocate(size_t bytes, size_t alignment, void* user) {
    Counter* c = (Counter*)user;
    void* p;
    if (alignment > 16) return NULL;
    p = malloc(bytes);
    if (p) c->held += bytes, ++c->blocks;
    return p;
}
static void countedFree(void* memory, size_t bytes, size_t alignment, void* user) {
    (void)alignment;
    ((Counter*)user)->held -= bytes;
    free(memory);
}

static unsigned char* readAll(const char* path, size_t* size) {
    FILE* f = fopen(path, "rb");
    unsigned char* data;
    long n;
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    n = ftell(f);
    fseek(f, 0, SEEK_SET);
    data = (unsigned char*)malloc((size_t)n);
    if (data && fread(data, 1, (size_t)n, f) != (size_t)n) {
        free(data);
        data = NULL;
    }
    fclose(f);
    *size = (size_t)n;
    return data;
}

int main(int argc, char** argv) {
    nimbus_volume *fromPath, *fromMemory;
    nimbus_sample_options o;
    unsigned char* bytes;
    size_t size = 0, i;
    enum { N = 37 };
    float px[N], py[N], pz[N], nx[N], ny[N], nz[N], r[N], g[N], b[N], sh[3 * 64], tiny[3];
    Counter counter = {0, 0};
    const unsigned char garbage[16] = {'n', 'o', 't', ' ', 'a', ' ', 'p', 'r', 'o', 'b', 'e', 0, 0, 0, 0, 0};

    if (argc != 2) {
        fprintf(stderr, "usage: c_api_test FILE.nprobe\n");
        return 2;
    }
    CHECK(nimbus_batch_kernel_isa() != NULL && nimbus_batch_kernel_isa()[0] != '\0', "the kernel's copy has a name");
    nimbus_set_batch_lanes(8);
    CHECK(nimbus_batch_lanes() >= 1 && nimbus_batch_lanes() <= 8, "8-lane blocks at most: %d", nimbus_batch_lanes());
    nimbus_set_batch_lanes(0);
    CHECK(nimbus_batch_lanes() >= 1 && nimbus_batch_lanes() <= 16, "the widest: %d", nimbus_batch_lanes());
    nimbus_sample_options_default(&o);
    CHECK(o.gradients == 1 && o.leak_aware == 1 && o.outside == NIMBUS_OUTSIDE_CLAMP && o.layer == NIMBUS_LAYER_TOTAL, "the C++ defaults");

    CHECK(nimbus_set_allocator(countedAllocate, NULL, &counter) != 0, "one function alone is refused");
    CHECK(nimbus_set_allocator(countedAllocate, countedFree, &counter) == 0, "%s", nimbus_last_error());
    fromPath = nimbus_volume_load(argv[1]);
    CHECK(fromPath != NULL, "%s", nimbus_last_error());
    bytes = readAll(argv[1], &size);
    CHECK(bytes != NULL, "could not read %s", argv[1]);
    fromMemory = nimbus_volume_load_memory(bytes, size, "seed in memory");
    free(bytes);
    CHECK(fromMemory != NULL, "%s", nimbus_last_error());
    if (!fromPath || !fromMemory) return 1;
    CHECK(nimbus_volume_order(fromPath) >= 1 && nimbus_volume_order(fromPath) == nimbus_volume_order(fromMemory), "order %d",
          nimbus_volume_order(fromPath));
    CHECK(nimbus_volume_bytes(fromPath) > 0, "bytes");
    CHECK(counter.blocks > 0 && counter.held == nimbus_held_bytes() && counter.held >= 2 * nimbus_volume_bytes(fromPath),
          "both volumes' arrays come from the allocator: %u bytes held, %u each", (unsigned)counter.held, (unsigned)nimbus_volume_bytes(fromPath));
    CHECK(nimbus_set_allocator(NULL, NULL, NULL) != 0 && strstr(nimbus_last_error(), "bytes from the current allocator are held") != NULL,
          "changing the allocator while its memory is held is refused: %s", nimbus_last_error());

    /* Points around the seed's lattice (a few metres of it), normals of every kind. */
    for (i = 0; i < N; ++i) {
        px[i] = -1.0f + 0.17f * (float)i;
        py[i] = 0.5f + 0.05f * (float)(i % 5);
        pz[i] = 2.0f - 0.11f * (float)i;
        nx[i] = (float)(i % 3) - 1.0f;
        ny[i] = i % 4 == 0 ? 0.0f : 1.0f;
        nz[i] = (float)(i % 2);
    }
    CHECK(nimbus_volume_irradiance_batch(fromPath, N, px, py, pz, nx, ny, nz, &o, r, g, b) == 0, "%s", nimbus_last_error());
    for (i = 0; i < N; ++i) {
        float p[3], n[3], e[3], m[3];
        p[0] = px[i], p[1] = py[i], p[2] = pz[i];
        n[0] = nx[i], n[1] = ny[i], n[2] = nz[i];
        CHECK(nimbus_volume_irradiance(fromPath, p, n, &o, e) == 0, "%s", nimbus_last_error());
        CHECK(nimbus_volume_irradiance(fromMemory, p, n, NULL, m) == 0, "%s", nimbus_last_error());
        CHECK(isfinite(e[0]) && isfinite(e[1]) && isfinite(e[2]), "point %u", (unsigned)i);
        /* The batch runs the kernel a single query runs, and the memory load is the same field. */
        CHECK(e[0] == r[i] && e[1] == g[i] && e[2] == b[i], "point %u: single %g, batch %g", (unsigned)i, (double)e[0], (double)r[i]);
        CHECK(memcmp(e, m, sizeof e) == 0, "point %u: path %g, memory %g", (unsigned)i, (double)e[0], (double)m[0]);
    }
    /* Fog: the same points with the normals as view directions where they are not zero; the
     * path and the memory load agree bit for bit; a g out of range and a zero view direction
     * are refused with the reason. */
    {
        float fr[N], fg[N], fb[N], mr[N], mg[N], mb[N];
        for (i = 0; i < N; ++i)
            if (nx[i] == 0.0f && ny[i] == 0.0f && nz[i] == 0.0f) ny[i] = -1.0f;
        CHECK(nimbus_volume_in_scattering_batch(fromPath, N, px, py, pz, nx, ny, nz, 0.8f, &o, fr, fg, fb) == 0, "%s", nimbus_last_error());
        CHECK(nimbus_volume_in_scattering_batch(fromMemory, N, px, py, pz, nx, ny, nz, 0.8f, NULL, mr, mg, mb) == 0, "%s", nimbus_last_error());
        for (i = 0; i < N; ++i) {
            CHECK(isfinite(fr[i]) && isfinite(fg[i]) && isfinite(fb[i]), "fog point %u", (unsigned)i);
            CHECK(fr[i] == mr[i] && fg[i] == mg[i] && fb[i] == mb[i], "fog point %u: path %g, memory %g", (unsigned)i, (double)fr[i], (double)mr[i]);
        }
        /* A volumetric shadow of all ones changes nothing, bit for bit; NULL is none. */
        {
            const size_t lights = nimbus_volume_runtime_light_count(fromPath);
            float* ones = (float*)malloc((lights > 0 ? lights : 1) * N * sizeof(float));
            size_t k;
            CHECK(ones != NULL, "allocation");
            for (k = 0; k < (lights > 0 ? lights : 1) * N; ++k) ones[k] = 1.0f;
            CHECK(nimbus_volume_in_scattering_batch_shadowed(fromPath, N, px, py, pz, nx, ny, nz, 0.8f, &o, ones, mr, mg, mb) == 0, "%s", nimbus_last_error());
            for (i = 0; i < N; ++i) CHECK(fr[i] == mr[i] && fb[i] == mb[i], "shadowed fog point %u: %g, unshadowed %g", (unsigned)i, (double)mr[i], (double)fr[i]);
            CHECK(nimbus_volume_in_scattering_batch_shadowed(fromPath, N, px, py, pz, nx, ny, nz, 0.8f, &o, NULL, mr, mg, mb) == 0, "%s", nimbus_last_error());
            for (i = 0; i < N; ++i) CHECK(fr[i] == mr[i], "fog point %u without a shadow", (unsigned)i);
            CHECK(nimbus_volume_in_scattering_batch_shadowed(fromPath, N, px, py, pz, nx, ny, nz, -1.0f, &o, ones, mr, mg, mb) != 0, "g = -1 is refused");
            CHECK(strstr(nimbus_last_error(), "nimbus_volume_in_scattering_batch_shadowed: g") != NULL, "%s", nimbus_last_error());
            free(ones);
        }
        CHECK(nimbus_volume_in_scattering_batch(fromPath, N, px, py, pz, nx, ny, nz, 1.0f, &o, fr, fg, fb) != 0, "g = 1 is refused");
        CHECK(strstr(nimbus_last_error(), "g: expected -1 < g < 1") != NULL, "%s", nimbus_last_error());
        nx[2] = ny[2] = nz[2] = 0.0f;
        CHECK(nimbus_volume_in_scattering_batch(fromPath, N, px, py, pz, nx, ny, nz, 0.5f, &o, fr, fg, fb) != 0, "a zero view direction is refused");
        CHECK(strstr(nimbus_last_error(), "view direction 2") != NULL, "%s", nimbus_last_error());
    }
    {
        const float p[3] = {0.5f, 0.5f, 0.5f}, n[3] = {0.0f, 1.0f, 0.0f};
        const size_t need = 3u * (size_t)(nimbus_volume_order(fromPath) * nimbus_volume_order(fromPath));
        CHECK(nimbus_volume_radiance_sh(fromPath, p, n, &o, sh, need) == 0, "%s", nimbus_last_error());
        CHECK(isfinite(sh[0]), "SH finite");
        CHECK(nimbus_volume_radiance_sh(fromPath, p, n, &o, tiny, need > 3 ? 2 : 0) != 0, "a buffer too small is refused");
        CHECK(strstr(nimbus_last_error(), "expected room for") != NULL, "the message says why: %s", nimbus_last_error());
        CHECK(nimbus_volume_irradiance(fromPath, NULL, n, &o, tiny) != 0, "a NULL argument is refused");
        CHECK(strstr(nimbus_last_error(), "nimbus_volume_irradiance") != NULL, "%s", nimbus_last_error());
        CHECK(nimbus_volume_set_fallback(fromPath, sh, 4) != 0, "a fallback of the wrong size is refused");
        CHECK(nimbus_volume_set_fallback(fromPath, sh, need - 3) != 0, "a fallback of whole triples, one short, is refused");
        CHECK(strstr(nimbus_last_error(), "nimbus_volume_set_fallback: sh: expected") != NULL, "%s", nimbus_last_error());
        {
            const size_t lights = nimbus_volume_runtime_light_count(fromPath);
            float visibility[1];
            if (lights > 1) {
                CHECK(nimbus_volume_light_visibility(fromPath, p, n, &o, visibility, 1) != 0, "too little room for the lights is refused");
                CHECK(strstr(nimbus_last_error(), "expected room for") != NULL, "%s", nimbus_last_error());
            }
            CHECK(nimbus_volume_light_visibility(fromPath, p, n, &o, lights ? visibility : NULL, lights ? 1 : 0) == (lights > 1),
                  "%s", nimbus_last_error());
        }
        CHECK(nimbus_volume_set_fallback(fromPath, sh, need) == 0, "%s", nimbus_last_error());
        CHECK(nimbus_volume_irradiance(fromPath, p, n, &o, tiny) == 0 && strcmp(nimbus_last_error(), "") == 0,
              "a call that succeeds clears the last error");
    }
    nimbus_volume_free(fromPath);
    nimbus_volume_free(fromMemory);
    nimbus_volume_free(NULL);
    CHECK(counter.held == 0 && nimbus_held_bytes() == 0, "every block went back: %u bytes held", (unsigned)counter.held);
    CHECK(nimbus_set_allocator(NULL, NULL, NULL) == 0, "%s", nimbus_last_error());

    CHECK(nimbus_volume_load("/nonexistent/level.nprobe") == NULL, "a missing file");
    CHECK(strstr(nimbus_last_error(), "/nonexistent/level.nprobe") != NULL, "the message names it: %s", nimbus_last_error());
    CHECK(nimbus_volume_load_memory(garbage, sizeof garbage, "pak:level") == NULL, "bytes that are no probe file");
    CHECK(strstr(nimbus_last_error(), "pak:level") != NULL && strstr(nimbus_last_error(), "NIMBUSPR") != NULL,
          "the message names the data and what was expected: %s", nimbus_last_error());
    if (failures) fprintf(stderr, "c_api_test: %d checks failed\n", failures);
    else printf("c_api_test: every check passed\n");
    return failures ? 1 : 0;
}
