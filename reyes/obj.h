/* obj.h: Wavefront OBJ meshes.
 *
 * Reads `v` and `f` lines (the `v/vt/vn` forms, negative indices); `vt`,
 * `vn`, `g`, `o`, `s`, `usemtl` and `mtllib` are accepted and ignored.  The
 * result is a face-vertex ry_mesh (Catmull-Clark, interpolateboundary edge
 * and corner), so a mesh from a DCC can be rendered as a subdivision surface
 * whose Ptex face ids follow the polygon order.  Bad indices, faces with
 * fewer than three vertices and absurd counts are errors naming the file and
 * line. */
#ifndef RY_OBJ_H
#define RY_OBJ_H

#include <stddef.h>

#include "err.h"
#include "scene.h"

int ry_obj_load(const char *path, ry_mesh *out, ry_err *err);
int ry_obj_parse(const char *name, const char *data, size_t len, ry_mesh *out, ry_err *err);

#endif
