/* rib.h: the RIB scene reader.
 *
 * Reads ASCII RIB (plain or gzip-compressed, detected from the first bytes),
 * keeps the RenderMan graphics state (options, attributes, transforms,
 * Declare'd types, coordinate systems, lights) and hands one complete
 * ry_scene to the caller at every WorldEnd.  It knows nothing of rendering.
 *
 * Unimplemented requests and options warn once (file:line, name) through the
 * log and reading goes on.  A syntax error, a missing archive, an include
 * loop or too deep nesting stop reading with an error "file:line:col: what
 * was expected" in err and a negative return.
 *
 * What the reader does beyond the RI basics, and how:
 *   - Frames: options set inside FrameBegin/FrameEnd are restored at
 *     FrameEnd; each WorldEnd hands over one scene whose opt.frame is the
 *     FrameBegin number (0 for a world outside any frame).  frame_first and
 *     frame_last filter on that number (last 0 = no upper bound, unless
 *     frames_set says the range is exactly as given); filtered
 *     worlds are still parsed, but no geometry is built for them.
 *   - ReadArchive "name" looks, in order, beside the file that reads it, on
 *     Option "searchpath" "archive", on opts.archive_path, then in the
 *     current directory.  Archives nest at most max_include_depth deep, and
 *     an archive that is already open (an include loop) is an error naming
 *     the chain.  A name ending in ".obj" (any case) is not RIB: it is loaded
 *     with ry_obj_load as a Catmull-Clark mesh with the current attributes
 *     and transform, like a SubdivisionMesh at that place.
 *   - Option "searchpath": "&" is the previous value, "@" (the renderer's
 *     default places, which it always searches) is dropped, and a relative
 *     entry is made relative to the directory of the file that sets it.
 *   - IfBegin/ElseIf/Else/IfEnd are evaluated ($Frame, $user:name,
 *     comparisons, && || !, =~); MotionBegin blocks use their first sample;
 *     ObjectBegin and ArchiveBegin bodies are skipped with a warning.
 *   - "__faceindex" or "faceid" that numbers a mesh's faces base, base+1,
 *     ... becomes ry_mesh.faceindex_base; Attribute "user" goes to
 *     attrs.user by name, other unknown attributes as "category:name".
 * Not supported: the binary RIB encoding (a clear error), motion blur,
 * instancing, quadrics other than Sphere, patches, curves, points. */
#ifndef RY_RIB_H
#define RY_RIB_H

#include <stddef.h>

#include "err.h"
#include "log.h"
#include "scene.h"

typedef struct ry_rib_opts {
    const char *archive_path; /* extra ':'-separated ReadArchive search path (CLI); may be NULL */
    int max_include_depth;    /* 0 = default (16) */
    long max_archive_reads;   /* archives read in all, repeats counted; 0 = default (100000) */
    size_t max_request_numbers; /* numbers in one request's arrays (and 64 more than an 8th
                                 * as many strings, 4096 more than twice as many bytes of
                                 * them, 64 more than a 32nd as many separate values);
                                 * 0 = default (2^27) */
    int frame_first, frame_last; /* only frames in [first, last] are handed over; 0 0 = all */
    int frames_set;           /* [first, last] as given, even 0 0 (reyes --frames 0) */
    int forbid_archives;      /* ReadArchive is an error: untrusted input never opens files */
    int unknown_fails;        /* a request no renderer has (a misspelt name) is an error, not
                               * a warning (reyes --strict) */
} ry_rib_opts;

/* Receives each finished frame and takes ownership of it (free it with
 * ry_scene_free).  Returns 0 to go on reading, non-zero to stop (that value
 * is returned by ry_rib_read_*). */
typedef int (*ry_rib_frame_fn)(void *ud, ry_scene *scene);

int ry_rib_read_file(const char *path, const ry_rib_opts *opts, ry_rib_frame_fn fn, void *ud,
                     ry_log *log, ry_err *err);

/* The same on a buffer; `name` is used in messages and as the base for
 * relative ReadArchive paths (its directory). */
int ry_rib_read_buffer(const char *name, const char *data, size_t len, const ry_rib_opts *opts,
                       ry_rib_frame_fn fn, void *ud, ry_log *log, ry_err *err);

#endif
