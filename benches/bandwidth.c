/* Memory bandwidth of this machine, to compare with what `dem bench` draws at 10^6 disks.
 * b[i] = a[i]*c + b[i] over two 512 MB arrays, five sweeps, on 1 and 2 threads.
 *   gcc -O2 -march=native -pthread benches/bandwidth.c -o /tmp/bandwidth && /tmp/bandwidth 1 && /tmp/bandwidth 2
 * Prints GB/s counting 24 bytes per element (read a, read b, write b); with the write-allocate
 * read of b the bus carries 4/3 of that. */
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#define N (64L * 1024 * 1024)
static double *a, *b;
static long threads;
static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}
static void *sweep(void *p) {
    long id = (long)p, lo = N / threads * id, hi = N / threads * (id + 1);
    for (int r = 0; r < 5; r++)
        for (long i = lo; i < hi; i++) b[i] = a[i] * 1.0000001 + b[i];
    return 0;
}
int main(int argc, char **argv) {
    threads = argc > 1 ? atol(argv[1]) : 1;
    if (threads < 1 || threads > 64) { fprintf(stderr, "usage: %s THREADS (1-64)\n", argv[0]); return 2; }
    a = malloc(8 * N);
    b = malloc(8 * N);
    if (!a || !b) { fprintf(stderr, "needs 1 GiB of memory\n"); return 1; }
    for (long i = 0; i < N; i++) a[i] = i, b[i] = 0;
    pthread_t th[64];
    double t0 = now();
    for (long i = 0; i < threads; i++) pthread_create(&th[i], 0, sweep, (void *)i);
    for (long i = 0; i < threads; i++) pthread_join(th[i], 0);
    double t = now() - t0;
    printf("%ld thread(s): %.1f GB/s (24 B per element: read a, read b, write b)\n", threads,
           5.0 * 24 * N / t / 1e9);
    return 0;
}
