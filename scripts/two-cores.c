/* Do the machine's two CPUs slow each other down? Each loop runs on one thread, then the
 * same loop, the same work for each thread, on two threads at once, the least time of
 * five rounds each; equal times mean the two CPUs do not share that hardware (two threads
 * of one core would share its divider, and its vector units, and take up to twice as
 * long). docs/performance.md (earlier side-by-side runs) quotes it.
 *
 *   gcc -O2 -mavx2 -mfma -fno-tree-vectorize -pthread scripts/two-cores.c -o /tmp/two-cores
 *   /tmp/two-cores
 *
 * (`-fno-tree-vectorize` keeps the scalar loops scalar.)
 */
#include <immintrin.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

enum { STEPS = 50000000, CHAINS = 8 };
/* Each thread writes its own buffer this many times over. */
static const long BUFFER = 5 << 20, WRITES = 200;

/* Read at run time, so that the compiler cannot fold the loops' constants (a multiply by
 * a known 3 becomes a shift and an add). */
static volatile double one_plus = 1.0000001, half = 0.5;
static volatile int three = 3;

/* What each thread computed, so that no loop is optimised away; a slot per thread. */
static double results[2];

/* Eight independent chains in registers, so that each loop runs at its unit's throughput. */
static double divisions(void) {
    double x[CHAINS], d = one_plus;
    for (int k = 0; k < CHAINS; k++) x[k] = 1.0 + k;
    for (long i = 0; i < STEPS; i++)
        for (int k = 0; k < CHAINS; k++) x[k] /= d;
    return x[0] + x[CHAINS - 1];
}

static double scalar_fmas(void) {
    double x[CHAINS], d = one_plus, c = half;
    for (int k = 0; k < CHAINS; k++) x[k] = 1.0 + k;
    for (long i = 0; i < STEPS; i++)
        for (int k = 0; k < CHAINS; k++) x[k] = __builtin_fma(x[k], d, c);
    return x[0] + x[CHAINS - 1];
}

static double wide_fmas(void) {
    __m256 x[CHAINS];
    const __m256 d = _mm256_set1_ps((float)one_plus), c = _mm256_set1_ps((float)half);
    for (int k = 0; k < CHAINS; k++) x[k] = _mm256_set1_ps(1.0f + k);
    for (long i = 0; i < STEPS; i++)
        for (int k = 0; k < CHAINS; k++) x[k] = _mm256_fmadd_ps(x[k], d, c);
    return _mm256_cvtss_f32(x[0]) + _mm256_cvtss_f32(x[CHAINS - 1]);
}

static double wide_multiplies(void) {
    __m256i x[CHAINS];
    const __m256i m = _mm256_set1_epi32(three);
    for (int k = 0; k < CHAINS; k++) x[k] = _mm256_set1_epi32(k + 1);
    for (long i = 0; i < STEPS; i++)
        for (int k = 0; k < CHAINS; k++) x[k] = _mm256_mullo_epi32(x[k], m);
    return _mm256_extract_epi32(x[0], 0) + _mm256_extract_epi32(x[CHAINS - 1], 0);
}

static double wide_adds(void) {
    __m256i x[CHAINS];
    const __m256i m = _mm256_set1_epi32(three);
    for (int k = 0; k < CHAINS; k++) x[k] = _mm256_set1_epi32(k + 1);
    for (long i = 0; i < STEPS; i++)
        for (int k = 0; k < CHAINS; k++) x[k] = _mm256_add_epi32(_mm256_xor_si256(x[k], m), m);
    return _mm256_extract_epi32(x[0], 0) + _mm256_extract_epi32(x[CHAINS - 1], 0);
}

static char *buffers[2];

static double writes(long part) {
    char *b = buffers[part];
    for (long r = 0; r < WRITES; r++)
        for (long i = 0; i < BUFFER; i += 32)
            _mm256_store_si256((__m256i *)(b + i), _mm256_set1_epi32((int)r));
    return b[BUFFER - 1];
}

static const struct {
    const char *name;
    double (*run)(void);
} loops[] = {{"scalar division", divisions},
             {"scalar FMA", scalar_fmas},
             {"256-bit FMA", wide_fmas},
             {"256-bit integer multiply", wide_multiplies},
             {"256-bit integer add/xor", wide_adds},
             {"writes, 5 MB a thread", NULL}};
enum { LOOPS = sizeof loops / sizeof loops[0] };
static int loop;

static void *run(void *arg) {
    long part = (long)arg;
    results[part] = loops[loop].run ? loops[loop].run() : writes(part);
    return NULL;
}

static double seconds(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + t.tv_nsec * 1e-9;
}

int main(void) {
    for (int k = 0; k < 2; k++) buffers[k] = aligned_alloc(64, BUFFER);
    for (loop = 0; loop < LOOPS; loop++) {
        // The least of five alternating rounds: the machine is shared, and others' work
        // only ever adds time.
        double took[3] = {0, 1e9, 1e9};
        for (int round = 0; round < 5; round++)
            for (int threads = 1; threads <= 2; threads++) {
                pthread_t t[2];
                double start = seconds();
                for (long k = 0; k < threads; k++) pthread_create(&t[k], NULL, run, (void *)k);
                for (int k = 0; k < threads; k++) pthread_join(t[k], NULL);
                double s = seconds() - start;
                took[threads] = s < took[threads] ? s : took[threads];
            }
        if (loops[loop].run)
            printf("%-26s 1 thread %.3f s, 2 threads %.3f s: %+.0f %% a thread\n",
                   loops[loop].name, took[1], took[2], 100 * (took[2] / took[1] - 1));
        else
            printf("%-26s 1 thread %5.1f GB/s, 2 threads %5.1f GB/s\n", loops[loop].name,
                   WRITES * BUFFER / took[1] / 1e9, 2 * WRITES * BUFFER / took[2] / 1e9);
    }
    // Keeps the results alive (and says nothing anyone needs to read).
    return results[0] + results[1] == 0.25;
}
