/* testutil.c: see testutil.h. */
#include "testutil.h"

#include <dirent.h>
#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

const char *tu_shared(const char *rel)
{
    static __thread char buf[8][1024];
    static __thread int slot;
    char *b = buf[slot++ & 7];
    snprintf(b, sizeof buf[0], "../shared/%s", rel);
    return b;
}

const char *tu_bin(const char *name)
{
    static __thread char buf[4][1024];
    static __thread int slot;
    char *b = buf[slot++ & 3];
    const char *env = NULL;
    if (strcmp(name, "reyes") == 0)
        env = getenv("REYES_BIN");
    else if (strcmp(name, "ptex") == 0)
        env = getenv("PTEX_BIN");
    if (env && *env)
        snprintf(b, sizeof buf[0], "%s", env);
    else
        snprintf(b, sizeof buf[0], "bin/%s", name);
    return b;
}

const char *tu_build(void)
{
    const char *b = getenv("REYES_BUILD");
    return b && *b ? b : "build/rel";
}

static void mkdirs(const char *path)
{
    char tmp[1024];
    snprintf(tmp, sizeof tmp, "%s", path);
    for (char *p = tmp + 1; *p; p++)
        if (*p == '/') {
            *p = 0;
            mkdir(tmp, 0777);
            *p = '/';
        }
    mkdir(tmp, 0777);
}

char *tu_tmpdir(const char *tag)
{
    char base[1024];
    snprintf(base, sizeof base, "%s/testtmp", tu_build());
    mkdirs(base);
    char *path = malloc(1200);
    snprintf(path, 1200, "%s/%s.XXXXXX", base, tag ? tag : "t");
    if (!mkdtemp(path)) {
        free(path);
        return NULL;
    }
    return path;
}

int tu_run(char **out, char **err, const char *fmt, ...)
{
    char cmd[8192];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(cmd, sizeof cmd, fmt, ap);
    va_end(ap);
    char outf[] = "/tmp/tu_outXXXXXX", errf[] = "/tmp/tu_errXXXXXX";
    int fo = mkstemp(outf), fe = mkstemp(errf);
    if (fo < 0 || fe < 0)
        return -1;
    close(fo);
    close(fe);
    char full[9000];
    snprintf(full, sizeof full, "( %s ) >%s 2>%s", cmd, outf, errf);
    int st = system(full);
    if (out)
        *out = tu_read_file(outf, NULL);
    if (err)
        *err = tu_read_file(errf, NULL);
    unlink(outf);
    unlink(errf);
    if (st == -1)
        return -1;
    if (WIFEXITED(st))
        return WEXITSTATUS(st);
    if (WIFSIGNALED(st))
        return 128 + WTERMSIG(st);
    return -1;
}

char *tu_read_file(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    size_t cap = 1 << 16, n = 0;
    char *buf = malloc(cap + 1);
    for (;;) {
        if (n == cap) {
            cap *= 2;
            buf = realloc(buf, cap + 1);
        }
        size_t got = fread(buf + n, 1, cap - n, f);
        if (got == 0)
            break;
        n += got;
    }
    fclose(f);
    buf[n] = 0;
    if (len)
        *len = n;
    return buf;
}

int tu_write_file(const char *path, const void *data, size_t len)
{
    FILE *f = fopen(path, "wb");
    if (!f)
        return -1;
    size_t w = fwrite(data, 1, len, f);
    return fclose(f) == 0 && w == len ? 0 : -1;
}

int tu_exists(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0;
}

void tu_list_add(tu_list *l, const char *s)
{
    if (l->n == l->cap) {
        l->cap = l->cap ? 2 * l->cap : 16;
        l->v = realloc(l->v, (size_t)l->cap * sizeof *l->v);
    }
    l->v[l->n++] = strdup(s);
}

void tu_list_free(tu_list *l)
{
    for (int i = 0; i < l->n; i++)
        free(l->v[i]);
    free(l->v);
    memset(l, 0, sizeof *l);
}

static int cmp_str(const void *a, const void *b) { return strcmp(*(char *const *)a, *(char *const *)b); }

static int has_suffix(const char *s, const char *suf)
{
    size_t n = strlen(s), m = strlen(suf);
    return n >= m && !strcmp(s + n - m, suf);
}

static void walk(const char *dir, const char *suffix, tu_list *out)
{
    DIR *d = opendir(dir);
    if (!d)
        return;
    struct dirent *e;
    while ((e = readdir(d))) {
        if (e->d_name[0] == '.')
            continue;
        char p[2048];
        snprintf(p, sizeof p, "%s/%s", dir, e->d_name);
        struct stat st;
        if (stat(p, &st) != 0)
            continue;
        if (S_ISDIR(st.st_mode))
            walk(p, suffix, out);
        else if (S_ISREG(st.st_mode) && has_suffix(e->d_name, suffix))
            tu_list_add(out, p);
    }
    closedir(d);
}

void tu_find_files(const char *dir, const char *suffix, tu_list *out)
{
    walk(dir, suffix, out);
    if (out->n)
        qsort(out->v, (size_t)out->n, sizeof *out->v, cmp_str);
}

const unsigned char *tu_exr_attr(const unsigned char *b, size_t len, const char *want,
                                 const char **type, unsigned *size)
{
    if (len < 8 || b[0] != 0x76 || b[1] != 0x2f || b[2] != 0x31 || b[3] != 0x01)
        return NULL;
    size_t p = 8;
    while (p < len && b[p]) {
        const char *name = (const char *)b + p;
        const unsigned char *nul = memchr(b + p, 0, len - p);
        if (!nul)
            return NULL;
        p = (size_t)(nul - b) + 1;
        const char *ty = (const char *)b + p;
        nul = p < len ? memchr(b + p, 0, len - p) : NULL;
        if (!nul)
            return NULL;
        p = (size_t)(nul - b) + 1;
        if (p + 4 > len)
            return NULL;
        unsigned n = b[p] | b[p + 1] << 8 | b[p + 2] << 16 | (unsigned)b[p + 3] << 24;
        p += 4;
        if (n > len - p)
            return NULL;
        if (!strcmp(name, want)) {
            if (type)
                *type = ty;
            if (size)
                *size = n;
            return b + p;
        }
        p += n;
    }
    return NULL;
}
