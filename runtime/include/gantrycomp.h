/* gantrycomp runtime: C API of the f32 compensation engine.
 *
 * Storage: reserve GC_ENGINE_SIZE bytes aligned to 8 (a static gc_engine),
 * initialise it with gc_engine_init and do not move it afterwards. The
 * functions are not reentrant: call them from one task.
 * Units: positions mm, velocities mm/min, temperatures degC, time s,
 * offsets um. Images of format 1 and 2 load.
 * Checked against runtime/src/capi.rs by tests/tests/capi.rs. */
#ifndef GANTRYCOMP_H
#define GANTRYCOMP_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define GC_ENGINE_SIZE 49152

/* The largest plan an image may hold (GC_TOO_LARGE beyond); gantrycomp
 * generate refuses a plan over these limits. */
#define GC_MAX_TABLES 32
#define GC_MAX_TERMS 64
#define GC_MAX_VALUES 4096
/* Temperature inputs of a plan (gc_engine_cycle_inputs' temp_c). */
#define GC_MAX_TEMPERATURES 4

/* Return codes: 0 success, > 0 cycle fault (outputs held), < 0 error. */
#define GC_OK 0
#define GC_NULL (-1)
#define GC_NOT_READY (-2)
#define GC_TRUNCATED (-11)
#define GC_BAD_MAGIC (-12)
#define GC_VERSION (-13)
#define GC_LENGTH (-14)
#define GC_TOO_LARGE (-15)
#define GC_CRC (-16)
#define GC_INVALID_PLAN (-17)
#define GC_PLAN_MISMATCH (-20)
#define GC_NON_FINITE_INPUT 1
#define GC_NON_FINITE_OFFSET 2

/* Status word bits. */
#define GC_STATUS_FAULT 0x0001u
#define GC_STATUS_CLAMPED 0x0002u
#define GC_STATUS_SLEW_LIMITED 0x0004u
#define GC_STATUS_OUT_OF_RANGE 0x0008u
#define GC_STATUS_SWAPPED 0x0010u
#define GC_STATUS_STANDBY 0x0020u
#define GC_STATUS_FAULT_LATCHED 0x0040u
/* A temperature or time-since-power-on reading was NaN or out of range:
 * the last valid one was used (not a fault). */
#define GC_STATUS_INPUT_HELD 0x0080u

typedef struct gc_engine {
    _Alignas(8) uint8_t opaque[GC_ENGINE_SIZE];
} gc_engine;

size_t gc_engine_size(void);
int32_t gc_engine_init(gc_engine *e, const uint8_t *image, size_t len);
int32_t gc_engine_load_standby(gc_engine *e, const uint8_t *image, size_t len);
void gc_engine_request_swap(gc_engine *e);
void gc_engine_acknowledge(gc_engine *e);
/* One cycle without temperature or time readings (a plan that reads them
 * holds them and sets GC_STATUS_INPUT_HELD). */
int32_t gc_engine_cycle(gc_engine *e, const float q_mm[3], const float v_mm_min[3],
                        float offsets_um[4], uint16_t *status);
/* One cycle with the temperatures (degC; NULL: no reading) and the time
 * since power-on (s; NAN: no reading). */
int32_t gc_engine_cycle_inputs(gc_engine *e, const float q_mm[3], const float v_mm_min[3],
                               const float temp_c[GC_MAX_TEMPERATURES], float t_on_s,
                               float offsets_um[4], uint16_t *status);

#ifdef __cplusplus
}
#endif
#endif /* GANTRYCOMP_H */
