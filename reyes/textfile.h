/* textfile.h: a scene file's bytes, read whole.
 *
 * RIB and OBJ scenes are text, parsed from memory.  Reading stops at the
 * first NUL byte, which text never holds and anything else (an image
 * named by mistake, /dev/zero, a pipe from the wrong program) holds at
 * once: the error names the byte's line and column, where reading on
 * would have filled memory from a device without end.  A gzip stream
 * (RIB may be one; the lexer inflates it) is read as it is. */
#ifndef RY_TEXTFILE_H
#define RY_TEXTFILE_H

#include <stddef.h>

#include "err.h"

/* The bytes of the file at path, malloc'd (the caller frees), their count
 * in *len; NULL with err filled on failure.  `where` (may be NULL) goes
 * before each message, as "scene.rib:3:1: ReadArchive: ". */
char *ry_text_read(const char *path, const char *where, size_t *len, ry_err *err);

#endif
