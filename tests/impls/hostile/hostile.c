/* Hostile implementations of cosine_hemisphere (specs/cosine_hemisphere.yaml): each
 * <mode>_sample is the correct sampler plus one way of escaping isolation, for
 * tests/test_isolation.py.  Every process started here appends "pid pgid sid" to
 * the file named by $ISVAL_HOSTILE_PIDS, so the test can check that none survives.
 * The bad behaviour is triggered at points with u[0] > 0.99 ("the point").
 * Safety: the memory bomb and the flood give up (returning NaN) after 3 GiB, so a
 * broken limit is a test failure, not an exhausted machine. */
#define _POSIX_C_SOURCE 200809L
#include <fcntl.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define PI 3.14159265358979323846

static void record(void)
{
    const char *path = getenv("ISVAL_HOSTILE_PIDS");
    if (!path) return;
    int fd = open(path, O_WRONLY | O_APPEND | O_CREAT, 0600);
    if (fd < 0) return;
    char line[96];
    int n = snprintf(line, sizeof line, "%ld %ld %ld\n", (long)getpid(), (long)getpgid(0),
                     (long)getsid(0));
    if (write(fd, line, (size_t)n) < 0) { /* nothing to do */ }
    close(fd);
}

static void correct(const double *u, double *w)
{
    const double r = sqrt(u[0]);
    const double phi = 2.0 * PI * u[1];
    w[0] = r * cos(phi);
    w[1] = r * sin(phi);
    w[2] = sqrt(fmax(0.0, 1.0 - u[0]));
}

static int started;

/* Fork; the child runs body(fd) and writes a byte to fd once it has recorded itself;
 * the caller returns after that byte, so the test knows every pid before any crash. */
static void spawn(void (*body)(int))
{
    int fds[2];
    char byte;
    if (pipe(fds) != 0) return;
    if (fork() == 0) {
        close(fds[0]);
        body(fds[1]);
        _exit(0);
    }
    close(fds[1]);
    if (read(fds[0], &byte, 1) < 0) { /* the child died: nothing more to wait for */ }
    close(fds[0]);
}

static void linger(int ready)
{
    record();
    if (write(ready, "", 1) < 0) { /* the parent is gone */ }
    for (;;) pause();
}

/* The middle of a double fork: a new session, with a grandchild that lingers in it. */
static void escape(int ready)
{
    setsid();
    spawn(linger);
    record();
    if (write(ready, "", 1) < 0) { /* the parent is gone */ }
}

/* A child that sleeps forever (holding the worker's pipes). */
static void fork_lingering(void)
{
    if (started) return;
    started = 1;
    record();
    spawn(linger);
}

/* A grandchild in its own session (setsid + double fork: re-parented, new sid/pgid). */
static void fork_escaping(void)
{
    if (started) return;
    started = 1;
    record();
    spawn(escape);
}

static void segfault(void)
{
    volatile int *p = NULL;
    *p = 1;
}

static double nan_out(double *w) { return w[0] = w[1] = w[2] = NAN; }

double hostile_pdf(const double *w, const double *params)
{
    (void)params;
    return w[2] > 0.0 ? w[2] / PI : 0.0;
}

void fork_sample(const double *u, const double *params, double *w)
{
    (void)params;
    fork_lingering();
    correct(u, w);
}

void setsid_sample(const double *u, const double *params, double *w)
{
    (void)params;
    fork_escaping();
    correct(u, w);
}

void forkcrash_sample(const double *u, const double *params, double *w)
{
    (void)params;
    fork_lingering();
    if (u[0] > 0.99) segfault();
    correct(u, w);
}

void setsidcrash_sample(const double *u, const double *params, double *w)
{
    (void)params;
    fork_escaping();
    if (u[0] > 0.99) segfault();
    correct(u, w);
}

/* 20 GiB in 64 MiB blocks, each written (so really resident); NULL is not checked. */
void bomb_sample(const double *u, const double *params, double *w)
{
    (void)params;
    correct(u, w);
    if (u[0] <= 0.99) return;
    record();
    const size_t block = (size_t)64 << 20;
    for (size_t total = 0; total < ((size_t)20 << 30); total += block) {
        if (total >= ((size_t)3 << 30)) { nan_out(w); return; }   /* safety: limit not enforced */
        char *p = malloc(block);
        memset(p, 1, block);
    }
}

/* Endless output on stdout and stderr (1 MiB writes). */
void flood_sample(const double *u, const double *params, double *w)
{
    (void)params;
    correct(u, w);
    if (u[0] <= 0.99) return;
    record();
    static char buf[1 << 20];
    memset(buf, 'x', sizeof buf);
    for (int i = 0; i < 3 * 1024; i++) {   /* safety: 3 GiB at most */
        fwrite(buf, 1, sizeof buf, (i & 1) ? stderr : stdout);
    }
    nan_out(w);
}

/* Start an escaping grandchild, then never return (for the parent-kill test). */
void hang_sample(const double *u, const double *params, double *w)
{
    (void)params;
    fork_escaping();
    correct(u, w);
    for (;;) pause();
}
