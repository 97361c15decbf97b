/* fuzz_obj.c: libFuzzer target for the OBJ reader (reyes/obj.c).
 * Any input must parse into a valid mesh or fail with a message; never
 * crash, hang or leak. */
#include <stddef.h>
#include <stdint.h>

#include "obj.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    ry_mesh m;
    ry_err err;
    if (ry_obj_parse("fuzz.obj", (const char *)data, size, &m, &err) == 0)
        ry_mesh_free(&m);
    return 0;
}
