/* imgout.c: picks the writer for a format, owns the temporary name and the
 * rename, and loads the OpenImageIO shim (reyes_oiio.so) on first use.
 *
 * The handle and the two entry points are process-wide, set exactly once
 * under pthread_once and never changed afterwards: the one piece of global
 * state in the renderer, because a loaded library is a property of the
 * process.  The shim is looked for, in order, in $REYES_PLUGIN_DIR, in
 * the build's library directory (compiled in), and beside the executable
 * (../lib). */
#define _GNU_SOURCE /* O_TMPFILE, Linux's */
#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "imgout.h"
#include "imgout_exr.h"

#ifndef RY_PLUGIN_DIR
#define RY_PLUGIN_DIR "lib"
#endif

static pthread_once_t once = PTHREAD_ONCE_INIT;
static struct {
    ry_img_write_fn write;
    ry_img_read_fn read;
    char why[1024];
} shim;

static void *try_dir(const char *dir, char *tried, size_t n)
{
    char path[PATH_MAX];
    snprintf(path, sizeof path, "%s/reyes_oiio.so", dir);
    size_t len = strlen(tried);
    snprintf(tried + len, n - len, "%s%s", len ? ", " : "", path);
    if (access(path, R_OK) != 0)
        return NULL;
    void *h = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!h) {
        len = strlen(tried);
        snprintf(tried + len, n - len, " (%s)", dlerror());
    }
    return h;
}

static void load(void)
{
    char tried[768] = "";
    void *h = NULL;
    const char *env = getenv("REYES_PLUGIN_DIR");
    if (env && *env)
        h = try_dir(env, tried, sizeof tried);
    if (!h)
        h = try_dir(RY_PLUGIN_DIR, tried, sizeof tried);
    if (!h) {
        char exe[PATH_MAX];
        ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
        if (n > 0) {
            exe[n] = 0;
            char *slash = strrchr(exe, '/');
            if (slash) {
                strcpy(slash, "/../lib");
                h = try_dir(exe, tried, sizeof tried);
            }
        }
    }
    if (!h) {
        snprintf(shim.why, sizeof shim.why, "the image library shim is missing (looked for %s); "
                 "run make", tried);
        return;
    }
    shim.write = (ry_img_write_fn)dlsym(h, "ry_img_write_strips_oiio");
    shim.read = (ry_img_read_fn)dlsym(h, "ry_img_read_oiio");
    if (!shim.write || !shim.read)
        snprintf(shim.why, sizeof shim.why, "reyes_oiio.so lacks its entry points");
}

static void *preload_main(void *arg)
{
    (void)arg;
    pthread_once(&once, load);
    return NULL;
}

/* The preload thread, joined by ry_img_preload_settle: process-wide like
 * the handle it loads. */
static pthread_mutex_t preload_lock = PTHREAD_MUTEX_INITIALIZER;
static pthread_t preload_thread;
static int preload_running;

void ry_img_preload(void)
{
    static atomic_int started;
    if (atomic_exchange(&started, 1))
        return; /* loading or loaded */
    /* profilers that cannot follow OpenImageIO's libraries can keep it
     * from loading while the render runs */
    const char *no = getenv("REYES_NO_PRELOAD");
    if (no && *no && *no != '0')
        return;
    pthread_mutex_lock(&preload_lock);
    if (pthread_create(&preload_thread, NULL, preload_main, NULL) == 0)
        preload_running = 1;
    else
        pthread_once(&once, load); /* no thread: load now */
    pthread_mutex_unlock(&preload_lock);
}

void ry_img_preload_settle(void)
{
    pthread_mutex_lock(&preload_lock);
    if (preload_running) {
        pthread_join(preload_thread, NULL);
        preload_running = 0;
    }
    pthread_mutex_unlock(&preload_lock);
}

static const char *extension(const char *path)
{
    const char *dot = strrchr(path, '.');
    return dot && !strchr(dot, '/') ? dot : "";
}

static int is_exr(const char *path, const char *format)
{
    return format ? !strcmp(format, "openexr") : !strcasecmp(extension(path), ".exr");
}

int ry_img_needs_library(const char *path, const char *format)
{
    return !is_exr(path, format);
}

int ry_img_check_compression(const char *path, const char *format, const char *compression,
                             ry_err *err)
{
    int c = compression && is_exr(path, format) ? ry_exr_compression(compression) : 0;
    if (c >= 0)
        return 0;
    return ry_errf(err, RY_EINVAL,
                   "%s: %s OpenEXR compression \"%s\" (this build writes none, rle, zips, zip, "
                   "piz, pxr24, b44 and b44a)", path, c == -2 ? "cannot write the" : "unknown",
                   compression);
}

/* The directory part of path into dir ("." for none, "/" for the root);
 * 0, or -1 when it does not fit. */
static int dir_of(const char *path, char *dir, size_t n)
{
    const char *slash = strrchr(path, '/');
    int len = !slash ? snprintf(dir, n, ".")
                     : snprintf(dir, n, "%.*s", slash == path ? 1 : (int)(slash - path), path);
    return len < 0 || (size_t)len >= n ? -1 : 0;
}

/* The kernel's rule for following links (fs.protected_symlinks), which
 * following them by hand would bypass: a link in a sticky world-writable
 * directory (/tmp) is followed only if it is the caller's own or that
 * directory owner's.  Else another user's /tmp/r.exr -> /etc/shadow would
 * have a root render replace /etc/shadow. */
static int link_is_safe(const char *link, const struct stat *lst)
{
    char dir[PATH_MAX];
    if (dir_of(link, dir, sizeof dir))
        return 0;
    struct stat ds;
    if (stat(dir, &ds) != 0)
        return 0;
    return !((ds.st_mode & S_ISVTX) && (ds.st_mode & S_IWOTH)) || lst->st_uid == geteuid() ||
           lst->st_uid == ds.st_uid;
}

int ry_out_final_path(const char *path, char *out, size_t n, ry_err *err)
{
    char cur[PATH_MAX];
    if (snprintf(cur, sizeof cur, "%s", path) >= (int)sizeof cur)
        return ry_errf(err, RY_EINVAL, "%s: the file name is too long", path);
    struct stat st;
    /* what the name reaches, as the kernel follows it: a link into /proc
     * (/dev/stdout on a pipe) names no file the walk below could see */
    if (stat(path, &st) == 0 && !S_ISREG(st.st_mode) && !S_ISDIR(st.st_mode))
        return ry_errf(err, RY_EIO, "%s: cannot write it: it is not a regular file (a device, "
                       "FIFO or socket), which the finished file would replace", path);
    for (int hops = 0;; hops++) {
        if (lstat(cur, &st) != 0) {
            if (errno != ENOENT && errno != ENOTDIR)
                return ry_errf(err, RY_EIO, "%s: %s", path, strerror(errno));
            break; /* nothing there yet: a new file (whose directory the caller checks) */
        }
        if (!S_ISLNK(st.st_mode)) {
            if (S_ISDIR(st.st_mode))
                return ry_errf(err, RY_EIO, "%s: cannot write it: it is a directory", path);
            if (!S_ISREG(st.st_mode))
                return ry_errf(err, RY_EIO, "%s: cannot write it: it is not a regular file (a "
                               "device, FIFO or socket), which the finished file would replace",
                               path);
            break;
        }
        /* a link, perhaps to a file not written yet: where it points,
         * relative to the link's own directory */
        if (!link_is_safe(cur, &st))
            return ry_errf(err, RY_EIO, "%s: not followed: a symbolic link of another user in "
                           "a shared (sticky, world-writable) directory", path);
        char to[PATH_MAX], next[PATH_MAX];
        ssize_t len = hops < 16 ? readlink(cur, to, sizeof to - 1) : -1;
        if (len < 0)
            return ry_errf(err, RY_EIO, "%s: %s", path,
                           hops < 16 ? strerror(errno) : "too many symbolic links");
        to[len] = 0;
        const char *slash = strrchr(cur, '/');
        if (to[0] == '/' || !slash)
            snprintf(next, sizeof next, "%s", to);
        else if (snprintf(next, sizeof next, "%.*s/%s", (int)(slash - cur), cur, to) >=
                 (int)sizeof next)
            return ry_errf(err, RY_EINVAL, "%s: the file name is too long", path);
        memcpy(cur, next, sizeof cur);
    }
    if (snprintf(out, n, "%s", cur) >= (int)n)
        return ry_errf(err, RY_EINVAL, "%s: the file name is too long", path);
    return 0;
}

/* Whether the n bytes b begin as a file of a format this renderer writes. */
static int starts_as_image(const unsigned char *b, size_t n)
{
    static const unsigned char sig[][4] = {
        {0x76, 0x2f, 0x31, 0x01}, /* OpenEXR */
        {'I', 'I', '*', 0}, {'M', 'M', 0, '*'}, /* TIFF */
        {'I', 'I', '+', 0}, {'M', 'M', 0, '+'}, /* BigTIFF */
        {0x89, 'P', 'N', 'G'}, {0xff, 0xd8, 0xff, 0}, /* PNG, JPEG (3 bytes) */
    };
    for (size_t k = 0; k < sizeof sig / sizeof *sig; k++) {
        size_t len = sig[k][0] == 0xff ? 3 : 4;
        if (n >= len && !memcmp(b, sig[k], len))
            return 1;
    }
    return 0;
}

int ry_out_check_destination(const char *path, const char *kind,
                             int (*fits)(const unsigned char *head, size_t n), ry_err *err)
{
    char final[PATH_MAX];
    int rc = ry_out_final_path(path, final, sizeof final, err);
    if (rc)
        return rc;
    /* -o scene.rib for -o scene.exr, or -o the texture the scene reads:
     * replacing a file of another kind is never what was meant */
    int fd = fits ? open(final, O_RDONLY | O_NONBLOCK | O_CLOEXEC) : -1;
    if (fd >= 0) {
        unsigned char head[4];
        ssize_t got = read(fd, head, sizeof head);
        close(fd);
        if (got > 0 && !fits(head, (size_t)got))
            return ry_errf(err, RY_EIO, "%s: not replaced: the file there is not %s (a scene? a "
                           "texture?); remove it first or write elsewhere", path, kind);
    }
    /* the final file's directory (a link's target's) takes the temporary */
    char dir[PATH_MAX];
    if (dir_of(final, dir, sizeof dir))
        return ry_errf(err, RY_EINVAL, "%s: the file name is too long", path);
    struct stat st;
    if (stat(dir, &st) != 0)
        return ry_errf(err, RY_EIO, "%s: cannot write %s: directory %s: %s", path, kind, dir,
                       strerror(errno));
    if (!S_ISDIR(st.st_mode))
        return ry_errf(err, RY_EIO, "%s: cannot write %s: %s is not a directory", path, kind, dir);
    if (access(dir, W_OK | X_OK) != 0)
        return ry_errf(err, RY_EIO, "%s: cannot write %s: directory %s: %s", path, kind, dir,
                       strerror(errno));
    return 0;
}

int ry_img_check_destination(const char *path, ry_err *err)
{
    return ry_out_check_destination(path, "an image", starts_as_image, err);
}

/* An unnamed file (O_TMPFILE) in the directory of final, and the /proc
 * name it is opened by; -1 where the file system or /proc has none. */
static int open_anon(const char *final, char *name, size_t n)
{
#ifdef O_TMPFILE
    char dir[PATH_MAX];
    if (dir_of(final, dir, sizeof dir))
        return -1;
    int fd = open(dir, O_TMPFILE | O_RDWR | O_CLOEXEC, 0666);
    if (fd < 0)
        return -1;
    struct stat st;
    snprintf(name, n, "/proc/self/fd/%d", fd);
    if (stat(name, &st) == 0 && S_ISREG(st.st_mode))
        return fd;
    close(fd);
#else
    (void)final; (void)name; (void)n;
#endif
    return -1;
}

int ry_img_write_strips(const char *path, const ry_img_spec *spec, ry_img_fill_fn fill, void *ud,
                        ry_err *err)
{
    char final[PATH_MAX];
    int rc = ry_out_final_path(path, final, sizeof final, err);
    if (rc)
        return rc;
    /* OpenImageIO picks a format from the extension, so the real one stays
     * at the end of the temporary name. */
    char tmp[PATH_MAX]; /* the thread too: two frames of one process may write one name */
    if (snprintf(tmp, sizeof tmp, "%s.tmp-%ld-%ld%s", final, (long)getpid(), (long)gettid(),
                 extension(final)) >= (int)sizeof tmp)
        return ry_errf(err, RY_EINVAL, "%s: the file name is too long", path);
    /* Where the file system has them (O_TMPFILE), the image goes to an
     * unnamed file in the final file's directory, which the kernel frees
     * however the process ends: a render killed mid-write (SIGKILL, the
     * OOM killer) leaves nothing.  The writers open it by its /proc name;
     * complete, it is given its name (below). */
    char anon_path[64] = "";
    int anon = open_anon(final, anon_path, sizeof anon_path);
    const char *into = anon >= 0 ? anon_path : tmp;
    int floats = spec->type == RY_PIX_HALF || spec->type == RY_PIX_FLOAT;
    if (is_exr(path, spec->format) && floats) {
        rc = ry_exr_write(path, into, spec, fill, ud, spec->threads, err);
    } else {
        pthread_once(&once, load);
        if (!shim.write)
            rc = ry_errf(err, RY_EINTERNAL, "%s: %s", path, shim.why);
        else
            rc = shim.write(path, into, spec, fill, ud, err);
    }
    int placed = 0;
    if (!rc && anon >= 0) {
        /* a new file is linked in at its name at once, so there is no
         * moment when a kill could leave a temporary; one that replaces
         * another is linked to the temporary name, then renamed over it */
        if (linkat(AT_FDCWD, anon_path, AT_FDCWD, final, AT_SYMLINK_FOLLOW) == 0) {
            placed = 1;
        } else {
            unlink(tmp); /* a dead process's, with our pid and thread: it would be overwritten */
            if (linkat(AT_FDCWD, anon_path, AT_FDCWD, tmp, AT_SYMLINK_FOLLOW) != 0)
                rc = ry_errf(err, RY_EIO, "%s: cannot name the finished image %s: %s", path, tmp,
                             strerror(errno));
        }
    }
    if (anon >= 0)
        close(anon);
    if (!rc && !placed && rename(tmp, final) != 0)
        rc = ry_errf(err, RY_EIO, "%s: cannot rename the finished image into place", path);
    if (rc)
        unlink(tmp);
    return rc;
}

typedef struct whole {
    const unsigned char *pixels;
    size_t row;
} whole;

static int fill_whole(void *ud, int y0, int nrows, void *buf)
{
    const whole *w = ud;
    memcpy(buf, w->pixels + (size_t)y0 * w->row, (size_t)nrows * w->row);
    return 0;
}

int ry_img_write(const char *path, const ry_img_spec *spec, const void *pixels, ry_err *err)
{
    size_t es = spec->type == RY_PIX_UINT8 ? 1 : spec->type == RY_PIX_UINT16 ? 2 : 4;
    whole w = {pixels, (size_t)spec->width * spec->nchannels * es};
    return ry_img_write_strips(path, spec, fill_whole, &w, err);
}

int ry_img_read(const char *path, int *w, int *h, int *nch, float **pixels, ry_err *err)
{
    pthread_once(&once, load);
    if (!shim.read)
        return ry_errf(err, RY_EINTERNAL, "%s: %s", path, shim.why);
    return shim.read(path, w, h, nch, pixels, err);
}
