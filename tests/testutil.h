/* testutil.h: small helpers shared by the Criterion test files.
 *
 * Tests run from the project root (make test does this), so the shared
 * reference data is at ../shared and the binaries of the variant under test
 * are named by the environment (REYES_BIN, PTEX_BIN, REYES_SHADER_DIR,
 * REYES_BUILD), which the Makefile sets. */
#ifndef TESTUTIL_H
#define TESTUTIL_H

#include <stddef.h>

/* "../shared/<rel>" into a static per-call rotating buffer (8 slots). */
const char *tu_shared(const char *rel);
/* Path of a binary: "reyes" or "ptex" (from REYES_BIN / PTEX_BIN, else bin/). */
const char *tu_bin(const char *name);
/* The build directory of this variant (REYES_BUILD, else build/rel). */
const char *tu_build(void);
/* A fresh empty directory under <build>/testtmp; returns a malloc'd path. */
char *tu_tmpdir(const char *tag);
/* Runs a shell command; stdout and stderr are captured into malloc'd strings
 * when out/err are not NULL.  Returns the exit status (or 128+signal). */
int tu_run(char **out, char **err, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
/* Reads a whole file; returns malloc'd bytes (NUL-terminated) or NULL. */
char *tu_read_file(const char *path, size_t *len);
int tu_write_file(const char *path, const void *data, size_t len);
/* 1 if the file exists. */
int tu_exists(const char *path);

/* An attribute of an OpenEXR file's (first) header, found by walking the
 * bytes as the file layout defines them (magic, version, then "name\0
 * type\0 size value" up to an empty name), so tests do not rest on the
 * library that wrote the file.  Returns the value's bytes within the file
 * (type and size through the pointers) or NULL: not an EXR, truncated, or
 * no such attribute. */
const unsigned char *tu_exr_attr(const unsigned char *file, size_t len, const char *name,
                                 const char **type, unsigned *size);

/* A growing list of malloc'd strings. */
typedef struct tu_list {
    char **v;
    int n, cap;
} tu_list;
void tu_list_add(tu_list *l, const char *s);
void tu_list_free(tu_list *l);
/* Appends every regular file below dir (recursively, dot entries skipped)
 * whose name ends in suffix, then sorts the whole list by path. */
void tu_find_files(const char *dir, const char *suffix, tu_list *out);

#endif
