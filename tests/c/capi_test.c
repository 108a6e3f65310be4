/* Exercises the C API from C: load the built-in plan image, run cycles,
 * reject a corrupted image, swap bumplessly, hold on NaN. Returns the
 * number of failed checks. Called from tests/tests/capi.rs. */
#include <math.h>
#include <string.h>
#include "gantrycomp.h"

static gc_engine engine;
static uint8_t corrupt[16384];

int gc_c_test(const uint8_t *image, size_t len, float expect_x1_settled) {
    int fail = 0;
    float q[3] = {1000.0f, 500.0f, 15.0f}, v[3] = {0.0f, 0.0f, 0.0f}, off[4];
    uint16_t st = 0;
    if (gc_engine_size() > GC_ENGINE_SIZE) fail++;
    if (gc_engine_cycle(&engine, q, v, off, &st) != GC_NOT_READY) fail++;
    if (gc_engine_init(&engine, image, len) != GC_OK) return 100;
    for (int k = 0; k < 2000; k++) {
        if (gc_engine_cycle(&engine, q, v, off, &st) != GC_OK) fail++;
    }
    if (fabsf(off[0] - expect_x1_settled) > 1e-3f) fail++;
    if (len > sizeof corrupt) return 101;
    memcpy(corrupt, image, len);
    corrupt[len / 2] ^= 0x01;
    if (gc_engine_load_standby(&engine, corrupt, len) != GC_CRC) fail++;
    if (gc_engine_load_standby(&engine, image, len - 1) != GC_TRUNCATED &&
        gc_engine_load_standby(&engine, image, len - 1) != GC_LENGTH) fail++;
    if (gc_engine_load_standby(&engine, image, len) != GC_OK) fail++;
    gc_engine_request_swap(&engine);
    float before = off[0];
    if (gc_engine_cycle(&engine, q, v, off, &st) != GC_OK) fail++;
    if (!(st & GC_STATUS_SWAPPED)) fail++;
    if (fabsf(off[0] - before) > 1e-3f) fail++; /* same plan: nothing moves */
    float bad[3] = {NAN, 0.0f, 0.0f};
    if (gc_engine_cycle(&engine, bad, v, off, &st) != GC_NON_FINITE_INPUT) fail++;
    if (!(st & GC_STATUS_FAULT) || fabsf(off[0] - before) > 1e-3f) fail++;
    gc_engine_acknowledge(&engine);
    if (gc_engine_cycle(&engine, q, v, off, &st) != GC_OK || (st & GC_STATUS_FAULT_LATCHED)) fail++;
    if (gc_engine_init(NULL, image, len) != GC_NULL) fail++;
    return fail;
}

/* A format-2 image (temperature, time, velocity, 2-D and periodic terms):
 * settled offsets at a state with readings equal `expect_valid`; a failed
 * sensor holds its last reading (GC_STATUS_INPUT_HELD, not a fault);
 * without readings (gc_engine_cycle) the plan holds them too. */
static gc_engine engine2;

int gc_c_test_inputs(const uint8_t *image, size_t len, const float q[3], const float v[3],
                     const float temp[GC_MAX_TEMPERATURES], float t_on_s,
                     const float expect_valid[4]) {
    int fail = 0;
    float off[4];
    uint16_t st = 0;
    if (gc_engine_init(&engine2, image, len) != GC_OK) return 100;
    for (int k = 0; k < 4000; k++) {
        if (gc_engine_cycle_inputs(&engine2, q, v, temp, t_on_s, off, &st) != GC_OK) fail++;
    }
    for (int s = 0; s < 4; s++) {
        if (fabsf(off[s] - expect_valid[s]) > 1e-3f) fail++;
    }
    if (st & GC_STATUS_INPUT_HELD) fail++;
    float bad[GC_MAX_TEMPERATURES];
    memcpy(bad, temp, sizeof bad);
    bad[0] = NAN;
    float held[4];
    if (gc_engine_cycle_inputs(&engine2, q, v, bad, t_on_s, held, &st) != GC_OK) fail++;
    if (!(st & GC_STATUS_INPUT_HELD) || (st & GC_STATUS_FAULT)) fail++;
    for (int s = 0; s < 4; s++) {
        if (fabsf(held[s] - off[s]) > 1e-6f) fail++;
    }
    bad[0] = 1000.0f; /* out of range */
    if (gc_engine_cycle_inputs(&engine2, q, v, bad, t_on_s, held, &st) != GC_OK) fail++;
    if (!(st & GC_STATUS_INPUT_HELD)) fail++;
    if (gc_engine_cycle_inputs(&engine2, q, v, NULL, NAN, held, &st) != GC_OK) fail++;
    if (!(st & GC_STATUS_INPUT_HELD)) fail++;
    for (int s = 0; s < 4; s++) {
        if (fabsf(held[s] - off[s]) > 1e-6f) fail++;
    }
    if (gc_engine_cycle(&engine2, q, v, held, &st) != GC_OK || !(st & GC_STATUS_INPUT_HELD)) fail++;
    return fail;
}
