/* Memory bandwidth of this machine, to compare with what `dem bench` draws at 10^6 disks.
 *   gcc -O3 -march=native -pthread benches/bandwidth.c -o /tmp/bandwidth && /tmp/bandwidth 1 && /tmp/bandwidth 2
 * Two kernels, each thread on its own slice, five sweeps, arrays far beyond the caches:
 *  - triad: b[i] = a[i]*c + b[i] over two 512 MB arrays (one read and one read-write stream);
 *    GB/s counting 24 bytes per element (read a, read b, write b).
 *  - kick: the shape of dem's kick-drift pass, 10^7 disks (880 MB): positions, velocities and
 *    forces (2 f64 each), angle, spin, torque, 1/m, 1/I, 160 bytes per disk (88 read, 72
 *    written), eleven streams read and eight written, blocks of 2048 disks from the last one
 *    down as dem sweeps them.
 * This VM gives one core far more with many streams in flight than with two (2026-12-15:
 * triad 8-10 GB/s, kick 20-24 GB/s on one thread), so the kick figure is the one to hold dem's
 * bytes per particle-step against. */
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#define N (64L * 1024 * 1024)
#define DISKS (10L * 1000 * 1000)
#define BLOCK 2048
static double *a, *b;
static double *px, *vx, *fx, *an, *om, *tq, *im, *ii;
static long threads;
static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}
static void *triad(void *p) {
    long id = (long)p, lo = N / threads * id, hi = N / threads * (id + 1);
    for (int r = 0; r < 5; r++)
        for (long i = lo; i < hi; i++) b[i] = a[i] * 1.0000001 + b[i];
    return 0;
}
static void *kick(void *p) {
    long id = (long)p, blocks = DISKS / BLOCK;
    long first = blocks / threads * id, last = blocks / threads * (id + 1);
    const double dt = 1e-7;
    for (int r = 0; r < 5; r++)
        for (long k = last - 1; k >= first; k--)
            for (long i = k * BLOCK; i < (k + 1) * BLOCK; i++) {
                double m = im[i] * dt;
                vx[2 * i] += fx[2 * i] * m;
                vx[2 * i + 1] += fx[2 * i + 1] * m;
                fx[2 * i] = 0;
                fx[2 * i + 1] = 0;
                px[2 * i] += vx[2 * i] * dt;
                px[2 * i + 1] += vx[2 * i + 1] * dt;
                om[i] += tq[i] * ii[i] * dt;
                tq[i] = 0;
                an[i] += om[i] * dt;
            }
    return 0;
}
static double timed(void *(*f)(void *)) {
    pthread_t th[64];
    double t0 = now();
    for (long i = 0; i < threads; i++) pthread_create(&th[i], 0, f, (void *)i);
    for (long i = 0; i < threads; i++) pthread_join(th[i], 0);
    return now() - t0;
}
int main(int argc, char **argv) {
    threads = argc > 1 ? atol(argv[1]) : 1;
    if (threads < 1 || threads > 64) { fprintf(stderr, "usage: %s THREADS (1-64)\n", argv[0]); return 2; }
    a = malloc(8 * N);
    b = malloc(8 * N);
    px = malloc(16 * DISKS), vx = malloc(16 * DISKS), fx = malloc(16 * DISKS);
    an = malloc(8 * DISKS), om = malloc(8 * DISKS), tq = malloc(8 * DISKS);
    im = malloc(8 * DISKS), ii = malloc(8 * DISKS);
    if (!a || !b || !px || !vx || !fx || !an || !om || !tq || !im || !ii) {
        fprintf(stderr, "needs 2 GiB of memory\n");
        return 1;
    }
    for (long i = 0; i < N; i++) a[i] = i, b[i] = 0;
    for (long i = 0; i < 2 * DISKS; i++) px[i] = i, vx[i] = 1, fx[i] = 0.5;
    for (long i = 0; i < DISKS; i++) an[i] = 0, om[i] = 1, tq[i] = 1, im[i] = 1, ii[i] = 1;
    double t = timed(triad);
    printf("%ld thread(s), triad: %.1f GB/s (24 B per element: read a, read b, write b)\n",
           threads, 5.0 * 24 * N / t / 1e9);
    t = timed(kick);
    double check = 0;
    for (long i = 0; i < DISKS; i += 4097) check += px[2 * i] + vx[2 * i] + an[i] + om[i];
    printf("%ld thread(s), kick:  %.1f GB/s (160 B per disk: 88 read, 72 written; %.2f ns per "
           "disk; check %g)\n",
           threads, 5.0 * 160 * (DISKS / BLOCK * BLOCK) / t / 1e9,
           t * 1e9 / (5.0 * (DISKS / BLOCK * BLOCK)) * threads, check);
    return 0;
}
