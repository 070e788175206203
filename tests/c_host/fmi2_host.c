/*
 * fmi2_host.c -- a minimal FMI 2.0 co-simulation master in plain C (libdl only), used by the tests and
 * benchmarks as "a host that is not Python".
 *
 * It reads a script on stdin, one command a line:
 *   fmu <name> <unzip dir> <model identifier> <guid>   load binaries/linux64/<id>.so and instantiate
 *   real <fmu> <vr> <value>                           a start value (set in initialization mode)
 *   conn <src fmu> <vr> <dst fmu> <vr>                a Real connection (Jacobi: outputs at t feed the
 *                                                     inputs of the step from t)
 *   record <fmu> <vr>                                 print its RMS and number of distinct values over
 *                                                     the run's steps
 *   run <stop time> <step size> <threads>             initialize and step all FMUs (threads 0: in the
 *                                                     main thread; n > 0: in n host threads started one
 *                                                     after the other, each running its share of steps)
 *   unload <fmu> <steps after>                        free and dlclose it, then step the others on
 *   state <fmu>                                       after run: FMU state through bytes, corrupted and
 *                                                     truncated bytes refused, fmi2Reset, initialized again
 *   end
 * Exit status: 0 ok, 2 bad script or missing symbol, 3 an FMI call failed (status > fmi2Warning).
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2Functions.h"

#define MAX_FMUS 8
#define MAX_CONNS 64
#define MAX_RECORDS 8
#define MAX_REALS 64

typedef struct {
    char name[64];
    void *lib;
    fmi2Component c;
    fmi2InstantiateTYPE *Instantiate;
    fmi2FreeInstanceTYPE *FreeInstance;
    fmi2SetupExperimentTYPE *SetupExperiment;
    fmi2EnterInitializationModeTYPE *EnterInitializationMode;
    fmi2ExitInitializationModeTYPE *ExitInitializationMode;
    fmi2TerminateTYPE *Terminate;
    fmi2SetRealTYPE *SetReal;
    fmi2GetRealTYPE *GetReal;
    fmi2DoStepTYPE *DoStep;
} Fmu;

/* the FMU-state functions, resolved only by the `state` command (not every FMU has them) */
typedef struct {
    fmi2GetFMUstateTYPE *GetFMUstate;
    fmi2SetFMUstateTYPE *SetFMUstate;
    fmi2FreeFMUstateTYPE *FreeFMUstate;
    fmi2SerializedFMUstateSizeTYPE *SerializedFMUstateSize;
    fmi2SerializeFMUstateTYPE *SerializeFMUstate;
    fmi2DeSerializeFMUstateTYPE *DeSerializeFMUstate;
    fmi2ResetTYPE *Reset;
} StateApi;

typedef struct { int src, dst; fmi2ValueReference src_vr, dst_vr; } Conn;
typedef struct { int fmu; fmi2ValueReference vr; double sum_sq; long n; double seen[4096]; long distinct; } Record;
typedef struct { int fmu; fmi2ValueReference vr; double value; } Start;

static Fmu fmus[MAX_FMUS];
static int n_fmus;
static Conn conns[MAX_CONNS];
static int n_conns;
static Record records[MAX_RECORDS];
static int n_records;
static Start starts[MAX_REALS];
static int n_starts;
static double t_now, h_step;
static long n_calls;

static void logger(fmi2ComponentEnvironment env, fmi2String inst, fmi2Status status, fmi2String cat,
                   fmi2String fmt, ...) {
    va_list ap;
    (void)env;
    printf("LOG %s %d %s: ", inst ? inst : "?", (int)status, cat ? cat : "(null)");
    va_start(ap, fmt);
    vprintf(fmt, ap);
    va_end(ap);
    printf("\n");
    fflush(stdout);
}

static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

static void check(fmi2Status st, const char *what, const Fmu *f) {
    ++n_calls;
    if (st > fmi2Warning) {
        printf("FAILED %s %s status %d at t = %g\n", what, f->name, (int)st, t_now);
        fflush(stdout);
        exit(3);
    }
}

static int find(const char *name) {
    int i;
    for (i = 0; i < n_fmus; ++i)
        if (strcmp(fmus[i].name, name) == 0)
            return i;
    printf("BAD SCRIPT: no fmu %s\n", name);
    exit(2);
}

#define RESOLVE(f, sym)                                                       \
    do {                                                                      \
        *(void **)&(f)->sym = dlsym((f)->lib, "fmi2" #sym);                   \
        if ((f)->sym == NULL) {                                               \
            printf("MISSING fmi2%s in %s\n", #sym, (f)->name);                \
            exit(2);                                                          \
        }                                                                     \
    } while (0)

static void load(const char *name, const char *dir, const char *id, const char *guid) {
    Fmu *f = &fmus[n_fmus++];
    char path[4096], uri[4096];
    snprintf(f->name, sizeof f->name, "%s", name);
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, id);
    snprintf(uri, sizeof uri, "file://%s/resources", dir);
    f->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (f->lib == NULL) {
        printf("DLOPEN %s\n", dlerror());
        exit(2);
    }
    RESOLVE(f, Instantiate); RESOLVE(f, FreeInstance); RESOLVE(f, SetupExperiment);
    RESOLVE(f, EnterInitializationMode); RESOLVE(f, ExitInitializationMode); RESOLVE(f, Terminate);
    RESOLVE(f, SetReal); RESOLVE(f, GetReal); RESOLVE(f, DoStep);
    f->c = f->Instantiate(name, fmi2CoSimulation, guid, uri, &callbacks, fmi2False, fmi2False);
    if (f->c == NULL) {
        printf("INSTANTIATE NULL %s\n", name);
        fflush(stdout);
        exit(3);
    }
}

static void exchange(void) {
    int i;
    for (i = 0; i < n_conns; ++i) {
        Fmu *src = &fmus[conns[i].src], *dst = &fmus[conns[i].dst];
        double v;
        if (src->c == NULL || dst->c == NULL)
            continue;
        check(src->GetReal(src->c, &conns[i].src_vr, 1, &v), "fmi2GetReal", src);
        check(dst->SetReal(dst->c, &conns[i].dst_vr, 1, &v), "fmi2SetReal", dst);
    }
}

static void sample(void) {
    int i;
    long k;
    for (i = 0; i < n_records; ++i) {
        Record *r = &records[i];
        Fmu *f = &fmus[r->fmu];
        double v;
        if (f->c == NULL)
            continue;
        check(f->GetReal(f->c, &r->vr, 1, &v), "fmi2GetReal", f);
        r->sum_sq += v * v;
        r->n += 1;
        for (k = 0; k < r->distinct && r->seen[k] != v; ++k) {}
        if (k == r->distinct && r->distinct < (long)(sizeof r->seen / sizeof r->seen[0]))
            r->seen[r->distinct++] = v;
    }
}

static void step_all(long n) {
    long k;
    int i;
    for (k = 0; k < n; ++k) {
        for (i = 0; i < n_fmus; ++i)
            if (fmus[i].c != NULL)
                check(fmus[i].DoStep(fmus[i].c, t_now, h_step, fmi2True), "fmi2DoStep", &fmus[i]);
        t_now += h_step;
        exchange();
        sample();
    }
}

static long pending_steps;
static void *stepper(void *arg) {
    (void)arg;
    step_all(pending_steps);
    return NULL;
}

static void run(double stop, double h, int threads) {
    int i;
    struct timespec a, b;
    h_step = h;
    for (i = 0; i < n_fmus; ++i) {
        Fmu *f = &fmus[i];
        check(f->SetupExperiment(f->c, fmi2False, 0.0, 0.0, fmi2True, stop), "fmi2SetupExperiment", f);
        check(f->EnterInitializationMode(f->c), "fmi2EnterInitializationMode", f);
    }
    for (i = 0; i < n_starts; ++i)
        check(fmus[starts[i].fmu].SetReal(fmus[starts[i].fmu].c, &starts[i].vr, 1, &starts[i].value),
              "fmi2SetReal", &fmus[starts[i].fmu]);
    for (i = 0; i < n_fmus; ++i)
        check(fmus[i].ExitInitializationMode(fmus[i].c), "fmi2ExitInitializationMode", &fmus[i]);
    exchange();
    exchange(); /* a second pass carries values through direct feedthrough */
    pending_steps = (long)floor(stop / h + 0.5);
    n_calls = 0;
    clock_gettime(CLOCK_MONOTONIC, &a);
    if (threads > 0) { /* one thread after the other, each running its share of the steps */
        long total = pending_steps, done = 0;
        int k;
        for (k = 0; k < threads; ++k) {
            pthread_t th;
            pending_steps = (total - done) / (threads - k);
            done += pending_steps;
            pthread_create(&th, NULL, stepper, NULL);
            pthread_join(th, NULL);
        }
        pending_steps = total;
    } else {
        step_all(pending_steps);
    }
    clock_gettime(CLOCK_MONOTONIC, &b);
    printf("STEPPED %ld steps, %ld calls in %.6f s\n", pending_steps, n_calls,
           (double)(b.tv_sec - a.tv_sec) + 1e-9 * (double)(b.tv_nsec - a.tv_nsec));
    for (i = 0; i < n_records; ++i) /* over the run's steps, before any unloading */
        printf("RECORD %s %u rms %.17g distinct %ld samples %ld\n", fmus[records[i].fmu].name, records[i].vr,
               records[i].n ? sqrt(records[i].sum_sq / (double)records[i].n) : 0.0, records[i].distinct,
               records[i].n);
    fflush(stdout);
}

static void unload(const char *name, long steps_after) {
    Fmu *f = &fmus[find(name)];
    check(f->Terminate(f->c), "fmi2Terminate", f);
    f->FreeInstance(f->c);
    f->c = NULL;
    if (dlclose(f->lib) != 0) {
        printf("DLCLOSE %s\n", dlerror());
        exit(2);
    }
    printf("UNLOADED %s\n", name);
    fflush(stdout);
    step_all(steps_after);
}

static void expect_refused(fmi2Status st, const char *what, const Fmu *f) {
    if (st != fmi2Error) {
        printf("NOT REFUSED %s %s status %d\n", what, f->name, (int)st);
        fflush(stdout);
        exit(3);
    }
}

static void state(const char *name) {
    Fmu *f = &fmus[find(name)];
    StateApi api;
    fmi2FMUstate s = NULL, copy = NULL, bad = NULL;
    size_t size = 0;
    fmi2Byte *bytes;
#define RESOLVE_STATE(sym)                                                    \
    do {                                                                      \
        *(void **)&api.sym = dlsym(f->lib, "fmi2" #sym);                      \
        if (api.sym == NULL) {                                                \
            printf("MISSING fmi2%s in %s\n", #sym, f->name);                  \
            exit(2);                                                          \
        }                                                                     \
    } while (0)
    RESOLVE_STATE(GetFMUstate); RESOLVE_STATE(SetFMUstate); RESOLVE_STATE(FreeFMUstate);
    RESOLVE_STATE(SerializedFMUstateSize); RESOLVE_STATE(SerializeFMUstate); RESOLVE_STATE(DeSerializeFMUstate);
    RESOLVE_STATE(Reset);
#undef RESOLVE_STATE
    check(api.GetFMUstate(f->c, &s), "fmi2GetFMUstate", f);
    check(api.SerializedFMUstateSize(f->c, s, &size), "fmi2SerializedFMUstateSize", f);
    bytes = (fmi2Byte *)malloc(size);
    check(api.SerializeFMUstate(f->c, s, bytes, size), "fmi2SerializeFMUstate", f);
    check(api.DeSerializeFMUstate(f->c, bytes, size, &copy), "fmi2DeSerializeFMUstate", f);
    bytes[size / 2] ^= 0x10;
    expect_refused(api.DeSerializeFMUstate(f->c, bytes, size, &bad), "corrupted state bytes", f);
    expect_refused(api.DeSerializeFMUstate(f->c, bytes, size / 3, &bad), "truncated state bytes", f);
    free(bytes);
    expect_refused(f->DoStep(f->c, t_now + 1.0, h_step, fmi2True), "a step at the wrong time", f);
    check(api.SetFMUstate(f->c, copy), "fmi2SetFMUstate", f);
    check(api.FreeFMUstate(f->c, &s), "fmi2FreeFMUstate", f);
    check(api.FreeFMUstate(f->c, &copy), "fmi2FreeFMUstate", f);
    check(api.Reset(f->c), "fmi2Reset", f);
    check(f->SetupExperiment(f->c, fmi2False, 0.0, t_now, fmi2False, 0.0), "fmi2SetupExperiment", f);
    check(f->EnterInitializationMode(f->c), "fmi2EnterInitializationMode", f);
    check(f->ExitInitializationMode(f->c), "fmi2ExitInitializationMode", f);
    printf("STATE %s\n", name);
    fflush(stdout);
}

int main(void) {
    char line[8192], a[4096], b[4096], c[4096], d[4096];
    while (fgets(line, sizeof line, stdin) != NULL) {
        double x, y;
        int k;
        long n;
        if (sscanf(line, "fmu %63s %4095s %4095s %4095s", a, b, c, d) == 4) {
            load(a, b, c, d);
        } else if (sscanf(line, "real %4095s %u %lf", a, &starts[n_starts].vr, &x) == 3) {
            starts[n_starts].fmu = find(a);
            starts[n_starts++].value = x;
        } else if (sscanf(line, "conn %4095s %u %4095s %u", a, &conns[n_conns].src_vr, b,
                          &conns[n_conns].dst_vr) == 4) {
            conns[n_conns].src = find(a);
            conns[n_conns++].dst = find(b);
        } else if (sscanf(line, "record %4095s %u", a, &records[n_records].vr) == 2) {
            records[n_records++].fmu = find(a);
        } else if (sscanf(line, "run %lf %lf %d", &x, &y, &k) == 3) {
            run(x, y, k);
        } else if (sscanf(line, "unload %4095s %ld", a, &n) == 2) {
            unload(a, n);
        } else if (sscanf(line, "state %4095s", a) == 1) {
            state(a);
        } else if (strncmp(line, "end", 3) == 0) {
            break;
        } else if (line[0] != '\n' && line[0] != '#') {
            printf("BAD SCRIPT: %s", line);
            return 2;
        }
    }
    printf("DONE\n");
    fflush(stdout);
    return 0;
}
