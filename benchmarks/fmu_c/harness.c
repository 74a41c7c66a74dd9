/* C-level cost of the uamkit FMUs' doStep (FMI 2.0 Co-Simulation), without any
 * interpreter in the way: dlopen()s libuamkit_fmu.so, instantiates the plant and the
 * trivial model (same binary, same calls) and times
 *   - doStep of 1 ms alone, and
 *   - set 4 inputs + doStep + get 12 outputs (the closed-loop pattern),
 * alternating plant and trivial rounds; prints the median over rounds of the mean per
 * step, in ns, and the ratio plant / trivial. The inputs set are the start values
 * (the plant's: the default vehicle's hover, arm on the paper trajectory).
 *
 * Build and run by hand (not in CI), see BENCHMARKS.md:
 *   cc -O2 -o /tmp/fmu_harness benchmarks/fmu_c/harness.c -ldl
 *   /tmp/fmu_harness target/release/libuamkit_fmu.so [rounds] [steps] [plant]
 * With a fourth argument `plant` or `trivial`, only that model runs (for callgrind:
 *   valgrind --tool=callgrind --toggle-collect=round_ns /tmp/fmu_harness LIB 1 5000 plant
 * then the inclusive Ir of fmi2DoStep, fmi2SetReal and fmi2GetReal over their calls).
 */
#define _POSIX_C_SOURCE 199309L
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

typedef void (*logger_t)(void *, const char *, int, const char *, const char *, ...);
typedef struct {
    logger_t logger;
    void *allocate, *free, *step_finished, *env;
} callbacks_t;
typedef void *(*instantiate_t)(const char *, int, const char *, const char *,
                               const callbacks_t *, int, int);
typedef int (*setup_t)(void *, int, double, double, int, double);
typedef int (*mode_t_)(void *);
typedef int (*dostep_t)(void *, double, double, int);
typedef int (*real_t)(void *, const unsigned *, size_t, double *);
typedef int (*set_real_t)(void *, const unsigned *, size_t, const double *);
typedef size_t (*describe_t)(int, int, const char *, char *, size_t);

static instantiate_t inst_;
static setup_t setup_;
static mode_t_ enter_, exit_, terminate_;
static void (*free_)(void *);
static dostep_t step_;
static set_real_t set_;
static real_t get_;

static void die(const char *m) {
    fprintf(stderr, "fmu_harness: error: %s\n", m);
    exit(1);
}

static void *sym(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) die(name);
    return f;
}

static void quiet(void *e, const char *n, int s, const char *c, const char *m, ...) {
    (void)e; (void)n; (void)c;
    if (s >= 3) fprintf(stderr, "fmu: %s\n", m);
}

/* The value reference of the variable `name` in the model description. */
static unsigned vr_of(const char *xml, const char *name) {
    char pat[128];
    snprintf(pat, sizeof pat, "name=\"%s\" valueReference=\"", name);
    const char *p = strstr(xml, pat);
    if (!p) die(name);
    return (unsigned)strtoul(p + strlen(pat), NULL, 10);
}

typedef struct {
    void *c;
    unsigned in[4], out[12];
    double u0[4]; /* the inputs' start values, set back at every step */
} model_t;

static model_t open_model(void *lib, const char *model, const char **ins, const char **outs) {
    describe_t describe = (describe_t)sym(lib, "uamkit_fmu_describe");
    size_t n = describe(0, 2, model, NULL, 0);
    char *xml = malloc(n);
    describe(0, 2, model, xml, n);
    const char *g = strstr(xml, "guid=\"");
    if (!g) die("guid");
    char guid[64] = {0};
    strncpy(guid, g + 6, strcspn(g + 6, "\""));
    model_t m;
    for (int i = 0; i < 4; i++) m.in[i] = vr_of(xml, ins[i]);
    for (int i = 0; i < 12; i++) m.out[i] = vr_of(xml, outs[i]);
    free(xml);
    static callbacks_t cb = {quiet, NULL, NULL, NULL, NULL};
    m.c = inst_(model, 1, guid, "", &cb, 0, 0);
    if (!m.c) die("instantiate");
    if (setup_(m.c, 0, 0.0, 0.0, 0, 0.0) || enter_(m.c) || exit_(m.c)) die("initialize");
    if (get_(m.c, m.in, 4, m.u0)) die("get the start inputs");
    return m;
}

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e9 + ts.tv_nsec;
}

/* Mean ns per step of `steps` steps from *t (advanced). */
static double round_ns(model_t *m, double *t, int steps, int closed) {
    const double *u = m->u0;
    double y[12];
    double t0 = now();
    for (int k = 0; k < steps; k++) {
        if (closed && set_(m->c, m->in, 4, u)) die("set");
        if (step_(m->c, *t, 0.001, 1)) die("doStep");
        if (closed && get_(m->c, m->out, 12, y)) die("get");
        *t += 0.001;
    }
    return (now() - t0) / steps;
}

static int cmp(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv) {
    if (argc < 2) die("usage: fmu_harness path/to/libuamkit_fmu.so [rounds] [steps]");
    int rounds = argc > 2 ? atoi(argv[2]) : 21;
    int steps = argc > 3 ? atoi(argv[3]) : 2000;
    const char *only = argc > 4 ? argv[4] : "";
    if (*only && strcmp(only, "plant") && strcmp(only, "trivial"))
        die("the fourth argument is `plant` or `trivial`");
    if (rounds < 1 || steps < 1) die("rounds and steps must be positive integers");
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) die(dlerror());
    inst_ = (instantiate_t)sym(lib, "fmi2Instantiate");
    setup_ = (setup_t)sym(lib, "fmi2SetupExperiment");
    enter_ = (mode_t_)sym(lib, "fmi2EnterInitializationMode");
    exit_ = (mode_t_)sym(lib, "fmi2ExitInitializationMode");
    terminate_ = (mode_t_)sym(lib, "fmi2Terminate");
    free_ = (void (*)(void *))sym(lib, "fmi2FreeInstance");
    step_ = (dostep_t)sym(lib, "fmi2DoStep");
    set_ = (set_real_t)sym(lib, "fmi2SetReal");
    get_ = (real_t)sym(lib, "fmi2GetReal");
    const char *pin[4] = {"f", "tau[1]", "tau[2]", "tau[3]"};
    const char *pout[12] = {"X[1]", "X[2]", "X[3]", "V[1]", "V[2]", "V[3]",
                            "euler[1]", "euler[2]", "euler[3]", "omega[1]", "omega[2]", "omega[3]"};
    const char *tin[4] = {"u[1]", "u[2]", "u[3]", "u[4]"};
    const char *tout[12] = {"y[1]", "y[2]", "y[3]", "y[4]", "y[5]", "y[6]",
                            "y[7]", "y[8]", "y[9]", "y[10]", "y[11]", "y[12]"};
    for (int closed = 0; closed < 2; closed++) {
        model_t plant = open_model(lib, "uamkit_plant", pin, pout);
        model_t triv = open_model(lib, "uamkit_trivial", tin, tout);
        double tp = 0.0, tt = 0.0;
        double *p = malloc(rounds * sizeof *p), *q = malloc(rounds * sizeof *q);
        for (int r = 0; r < rounds; r++) {
            p[r] = strcmp(only, "trivial") ? round_ns(&plant, &tp, steps, closed) : 1.0;
            q[r] = strcmp(only, "plant") ? round_ns(&triv, &tt, steps, closed) : 1.0;
        }
        qsort(p, rounds, sizeof *p, cmp);
        qsort(q, rounds, sizeof *q, cmp);
        double mp = p[rounds / 2], mq = q[rounds / 2];
        printf("%-26s plant %8.1f ns  trivial %7.1f ns  ratio %.2f  (median of %d rounds of %d steps)\n",
               closed ? "set 4 + doStep + get 12:" : "doStep (1 ms):", mp, mq, mp / mq, rounds, steps);
        terminate_(plant.c);
        terminate_(triv.c);
        free_(plant.c);
        free_(triv.c);
        free(p);
        free(q);
    }
    return 0;
}
