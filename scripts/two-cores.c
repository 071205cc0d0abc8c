/* Do the machine's two CPUs slow each other down? Each loop runs on one thread, then the
 * same loop (the same work per thread) on two threads at once, the least time of five
 * rounds each; equal times mean the two CPUs do not share that hardware (two threads of
 * one core would share its divider and take twice as long). The README's "Performance"
 * section quotes it.
 *
 *   gcc -O2 -mavx2 -mfma -fno-tree-vectorize -pthread scripts/two-cores.c -o /tmp/two-cores
 *   /tmp/two-cores
 */
#include <immintrin.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

enum { DIV, FMA, WIDE_FMA, WIDE_MUL, WIDE_ADD, WRITE, LOOPS };
static const char *names[LOOPS] = {"scalar division", "scalar FMA", "256-bit FMA",
                                   "256-bit integer multiply", "256-bit integer add/xor",
                                   "writes over 5 MB"};
static const long BUFFER = 5 << 20, WRITES = 200;
static int loop, threads;
static char *buffer;
static volatile double sink;

static void *run(void *arg) {
    long part = (long)arg;
    double x[8] = {1.1, 1.2, 1.3, 1.4, 1.5, 1.6, 1.7, 1.8};
    __m256 f[8];
    __m256i n[8];
    for (int k = 0; k < 8; k++) {
        f[k] = _mm256_set1_ps(1.0f + k * 0.1f);
        n[k] = _mm256_set1_epi32(k);
    }
    const __m256 d = _mm256_set1_ps(0.9999999f), c = _mm256_set1_ps(1e-7f);
    const __m256i three = _mm256_set1_epi32(3);
    for (long i = 0; loop != WRITE && i < 50000000; i++)
        for (int k = 0; k < 8; k++) switch (loop) {
            case DIV: x[k] = x[k] / 1.0000001; break;
            case FMA: x[k] = x[k] * 1.0000001 + 0.5; break;
            case WIDE_FMA: f[k] = _mm256_fmadd_ps(f[k], d, c); break;
            case WIDE_MUL: n[k] = _mm256_mullo_epi32(n[k], three); break;
            default: n[k] = _mm256_add_epi32(_mm256_xor_si256(n[k], three), three);
            }
    if (loop == WRITE) {
        long share = BUFFER / threads;
        for (int r = 0; r < WRITES; r++)
            for (long i = part * share; i < (part + 1) * share; i += 32)
                _mm256_store_si256((__m256i *)(buffer + i), _mm256_set1_epi32(r));
    }
    sink = x[0] + _mm256_cvtss_f32(f[0]) + _mm256_extract_epi32(n[0], 0);
    return NULL;
}

static double seconds(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + t.tv_nsec * 1e-9;
}

int main(void) {
    buffer = aligned_alloc(64, BUFFER);
    for (loop = 0; loop < LOOPS; loop++) {
        // The least of five alternating rounds: the machine is shared, and others' work
        // only ever adds time.
        double took[3] = {0, 1e9, 1e9};
        for (int round = 0; round < 5; round++)
            for (threads = 1; threads <= 2; threads++) {
                pthread_t t[2];
                double start = seconds();
                for (long k = 0; k < threads; k++) pthread_create(&t[k], NULL, run, (void *)k);
                for (int k = 0; k < threads; k++) pthread_join(t[k], NULL);
                double s = seconds() - start;
                took[threads] = s < took[threads] ? s : took[threads];
            }
        if (loop == WRITE)
            printf("%-26s 1 thread %5.1f GB/s, 2 threads %5.1f GB/s\n", names[loop],
                   WRITES * BUFFER / took[1] / 1e9, WRITES * BUFFER / took[2] / 1e9);
        else
            printf("%-26s 1 thread %.3f s, 2 threads %.3f s: %+.0f %% a thread\n", names[loop],
                   took[1], took[2], 100 * (took[2] / took[1] - 1));
    }
    return 0;
}
