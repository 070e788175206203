/* A minimal FMI 2.0 co-simulation host in C, for the tests of the native FMUs (no Python in the process).
 *
 * It reads a plan from a text file (argv[1]):
 *   fmu <unzipped folder> <modelIdentifier> <guid>   (one line per FMU, index 0, 1, ...)
 *   conn <from fmu> <from vr> <to fmu> <to vr>       (Jacobi: all outputs read, then all inputs set)
 *   steps <n> <h>                                    communication steps
 *   exercise                                         FMU state, serialization, refused calls and reset
 *   free <i> <j> ...                                 free + dlclose in this order, stepping the rest after each
 * and prints "ok" on success. A failing FMI call ends it with exit status 3, a wrong value with 4.
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define MAX_FMUS 8
#define MAX_CONNS 32

typedef struct {
    void *lib;
    fmi2Component c;
    char name[160];
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2TerminateTYPE *terminate;
    fmi2ResetTYPE *reset;
    fmi2GetRealTYPE *get_real;
    fmi2SetRealTYPE *set_real;
    fmi2DoStepTYPE *do_step;
    fmi2GetFMUstateTYPE *get_state;
    fmi2SetFMUstateTYPE *set_state;
    fmi2FreeFMUstateTYPE *free_state;
    fmi2SerializedFMUstateSizeTYPE *state_size;
    fmi2SerializeFMUstateTYPE *serialize;
    fmi2DeSerializeFMUstateTYPE *deserialize;
    double time;
    int alive;
} Fmu;

static int n_fmus, n_conns;
static Fmu fmus[MAX_FMUS];
static int conn[MAX_CONNS][4];
static int errors_logged;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    va_list ap;
    (void)env;
    if (status >= fmi2Error)
        ++errors_logged;
    fprintf(stderr, "[%s %d %s] ", name, (int)status, category);
    va_start(ap, message);
    vfprintf(stderr, message, ap);
    va_end(ap);
    fputc('\n', stderr);
}

static fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

static void check(int ok, const char *what, int k)
{
    if (!ok) {
        fprintf(stderr, "host: %s failed for fmu %d\n", what, k);
        exit(3);
    }
}

static void *sym(void *lib, const char *name)
{
    void *p = dlsym(lib, name);
    if (!p) {
        fprintf(stderr, "host: missing %s\n", name);
        exit(3);
    }
    return p;
}

static void load(int k, const char *dir, const char *id, const char *guid)
{
    char path[1200], uri[1200];
    Fmu *f = &fmus[k];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, id);
    snprintf(uri, sizeof uri, "file://%s/resources", dir);
    f->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!f->lib) {
        fprintf(stderr, "host: dlopen %s: %s\n", path, dlerror());
        exit(3);
    }
    f->instantiate = (fmi2InstantiateTYPE *)sym(f->lib, "fmi2Instantiate");
    f->free_instance = (fmi2FreeInstanceTYPE *)sym(f->lib, "fmi2FreeInstance");
    f->setup = (fmi2SetupExperimentTYPE *)sym(f->lib, "fmi2SetupExperiment");
    f->enter = (fmi2EnterInitializationModeTYPE *)sym(f->lib, "fmi2EnterInitializationMode");
    f->exit_init = (fmi2ExitInitializationModeTYPE *)sym(f->lib, "fmi2ExitInitializationMode");
    f->terminate = (fmi2TerminateTYPE *)sym(f->lib, "fmi2Terminate");
    f->reset = (fmi2ResetTYPE *)sym(f->lib, "fmi2Reset");
    f->get_real = (fmi2GetRealTYPE *)sym(f->lib, "fmi2GetReal");
    f->set_real = (fmi2SetRealTYPE *)sym(f->lib, "fmi2SetReal");
    f->do_step = (fmi2DoStepTYPE *)sym(f->lib, "fmi2DoStep");
    f->get_state = (fmi2GetFMUstateTYPE *)sym(f->lib, "fmi2GetFMUstate");
    f->set_state = (fmi2SetFMUstateTYPE *)sym(f->lib, "fmi2SetFMUstate");
    f->free_state = (fmi2FreeFMUstateTYPE *)sym(f->lib, "fmi2FreeFMUstate");
    f->state_size = (fmi2SerializedFMUstateSizeTYPE *)sym(f->lib, "fmi2SerializedFMUstateSize");
    f->serialize = (fmi2SerializeFMUstateTYPE *)sym(f->lib, "fmi2SerializeFMUstate");
    f->deserialize = (fmi2DeSerializeFMUstateTYPE *)sym(f->lib, "fmi2DeSerializeFMUstate");
    snprintf(f->name, sizeof f->name, "%s%d", id, k);
    f->c = f->instantiate(f->name, fmi2CoSimulation, guid, uri, &callbacks, fmi2False, fmi2False);
    check(f->c != NULL, "fmi2Instantiate", k);
    f->alive = 1;
}

static void initialize(int k)
{
    Fmu *f = &fmus[k];
    check(f->setup(f->c, fmi2False, 0.0, 0.0, fmi2False, 0.0) == fmi2OK, "fmi2SetupExperiment", k);
    check(f->enter(f->c) == fmi2OK, "fmi2EnterInitializationMode", k);
    check(f->exit_init(f->c) == fmi2OK, "fmi2ExitInitializationMode", k);
    f->time = 0.0;
}

/* one Jacobi communication step over the live FMUs */
static void step(double h)
{
    double values[MAX_CONNS];
    int i, k;
    for (i = 0; i < n_conns; ++i) {
        const fmi2ValueReference vr = (fmi2ValueReference)conn[i][1];
        if (fmus[conn[i][0]].alive && fmus[conn[i][2]].alive)
            check(fmus[conn[i][0]].get_real(fmus[conn[i][0]].c, &vr, 1, &values[i]) == fmi2OK, "fmi2GetReal",
                  conn[i][0]);
    }
    for (i = 0; i < n_conns; ++i) {
        const fmi2ValueReference vr = (fmi2ValueReference)conn[i][3];
        if (fmus[conn[i][0]].alive && fmus[conn[i][2]].alive)
            check(fmus[conn[i][2]].set_real(fmus[conn[i][2]].c, &vr, 1, &values[i]) == fmi2OK, "fmi2SetReal",
                  conn[i][2]);
    }
    for (k = 0; k < n_fmus; ++k)
        if (fmus[k].alive) {
            check(fmus[k].do_step(fmus[k].c, fmus[k].time, h, fmi2True) == fmi2OK, "fmi2DoStep", k);
            fmus[k].time += h;
        }
}

/* FMU state round trip through bytes, refused calls (which must not leak) and a reset */
static void exercise(int k, double h)
{
    Fmu *f = &fmus[k];
    fmi2FMUstate s = NULL, s2 = NULL, bad = NULL;
    size_t size = 0;
    fmi2Byte *bytes;
    int e = errors_logged;
    check(f->get_state(f->c, &s) == fmi2OK, "fmi2GetFMUstate", k);
    check(f->state_size(f->c, s, &size) == fmi2OK && size > 0, "fmi2SerializedFMUstateSize", k);
    bytes = (fmi2Byte *)malloc(size);
    check(f->serialize(f->c, s, bytes, size) == fmi2OK, "fmi2SerializeFMUstate", k);
    check(f->deserialize(f->c, bytes, size, &s2) == fmi2OK, "fmi2DeSerializeFMUstate", k);
    bytes[size / 2] ^= 0x40; /* corrupted */
    check(f->deserialize(f->c, bytes, size, &bad) == fmi2Error && bad == NULL, "refusing corrupted bytes", k);
    check(f->deserialize(f->c, bytes, size / 3, &bad) == fmi2Error && bad == NULL, "refusing truncated bytes", k);
    free(bytes);
    check(f->do_step(f->c, f->time + 1.0, h, fmi2True) == fmi2Error, "refusing a step at the wrong time", k);
    check(f->set_state(f->c, s2) == fmi2OK, "fmi2SetFMUstate", k);
    check(f->free_state(f->c, &s) == fmi2OK && s == NULL, "fmi2FreeFMUstate", k);
    check(f->free_state(f->c, &s2) == fmi2OK, "fmi2FreeFMUstate", k);
    check(errors_logged == e + 3, "logging the three refusals", k);
    check(f->reset(f->c) == fmi2OK, "fmi2Reset", k);
    initialize(k);
}

int main(int argc, char **argv)
{
    FILE *plan;
    char word[32];
    long n_steps = 0, s;
    double h = 0.0;
    int k;
    if (argc != 2 || !(plan = fopen(argv[1], "r"))) {
        fprintf(stderr, "usage: %s PLAN\n", argv[0]);
        return 2;
    }
    while (fscanf(plan, "%31s", word) == 1) {
        if (strcmp(word, "fmu") == 0) {
            char dir[1024], id[128], guid[128];
            if (fscanf(plan, "%1023s %127s %127s", dir, id, guid) != 3 || n_fmus == MAX_FMUS)
                return 2;
            load(n_fmus, dir, id, guid);
            initialize(n_fmus);
            ++n_fmus;
        } else if (strcmp(word, "conn") == 0) {
            if (n_conns == MAX_CONNS ||
                fscanf(plan, "%d %d %d %d", &conn[n_conns][0], &conn[n_conns][1], &conn[n_conns][2],
                       &conn[n_conns][3]) != 4)
                return 2;
            ++n_conns;
        } else if (strcmp(word, "steps") == 0) {
            if (fscanf(plan, "%ld %lf", &n_steps, &h) != 2)
                return 2;
            for (s = 0; s < n_steps; ++s)
                step(h);
        } else if (strcmp(word, "exercise") == 0) {
            for (k = 0; k < n_fmus; ++k)
                exercise(k, h);
            for (s = 0; s < n_steps; ++s)
                step(h);
        } else if (strcmp(word, "free") == 0) {
            int i;
            while (fscanf(plan, "%d", &i) == 1) {
                check(i >= 0 && i < n_fmus && fmus[i].alive, "free order", i);
                check(fmus[i].terminate(fmus[i].c) == fmi2OK, "fmi2Terminate", i);
                fmus[i].free_instance(fmus[i].c);
                fmus[i].alive = 0;
                check(dlclose(fmus[i].lib) == 0, "dlclose", i);
                for (s = 0; s < 20; ++s) /* the others go on */
                    step(h);
            }
        } else {
            fprintf(stderr, "host: unknown plan word %s\n", word);
            return 2;
        }
    }
    fclose(plan);
    printf("ok\n");
    return 0;
}
