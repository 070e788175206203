/* The inner loop of ambex's fixed-step master, in C.
 *
 * Python traces one communication step of an algorithm (which FMU functions it calls, in which order,
 * with which buffers) into an array of Op; ambex_run repeats that trace for many steps without going
 * back to Python in between, and records chosen values after every `decimation` steps. It stops at the
 * first FMI call that returns more than fmi2Warning and says which op and which step that was.
 * The FMUs' own costs are unchanged; what disappears is the master's per-call Python overhead.
 */
#include <stddef.h>

typedef int (*do_step_fn)(void *c, double t, double h, int no_set_prior);
typedef int (*get_real_fn)(void *c, const unsigned int *vr, size_t n, double *values);
typedef int (*set_real_fn)(void *c, const unsigned int *vr, size_t n, const double *values);

enum { OP_DO_STEP = 0, OP_GET_REAL = 1, OP_SET_REAL = 2, OP_COPY = 3, OP_MEAN = 4 };

typedef struct {
    int kind;
    int n;                   /* number of values (get/set) */
    void *fn;                /* fmi2DoStep / fmi2GetReal / fmi2SetReal of the FMU */
    void *component;         /* fmi2Component */
    const unsigned int *vr;  /* value references (get/set) */
    double *values;          /* buffer (get: written, set: read) */
    const double *src;       /* copy, mean: source slot */
    double *dst;             /* copy, mean: destination slot */
    const double *src2;      /* mean: second source slot (dst = (src + src2) / 2) */
    double t_offset;         /* do step: start time relative to the communication point */
    double step;             /* do step: step size */
} Op;

/* The layout of Op as this compiler laid it out: out[0] = sizeof(Op), then the offset of each field in
 * declaration order. native.py compares it with its ctypes declaration before it runs anything, so that
 * an edit on one side only is an error at load, not a wrong pointer at run time. Returns the count. */
int ambex_op_layout(size_t *out, int capacity)
{
    const size_t layout[] = {
        sizeof(Op), offsetof(Op, kind), offsetof(Op, n), offsetof(Op, fn), offsetof(Op, component),
        offsetof(Op, vr), offsetof(Op, values), offsetof(Op, src), offsetof(Op, dst), offsetof(Op, src2),
        offsetof(Op, t_offset), offsetof(Op, step)};
    const int count = (int)(sizeof(layout) / sizeof(layout[0]));
    int i;
    for (i = 0; i < count && i < capacity; ++i)
        out[i] = layout[i];
    return count;
}

/* Run `n_steps` communication steps of length h from t0 + first_step*h.
 * After every `decimation`-th step a row [t, *record[0], ..., *record[n_record-1]] is appended to rows.
 * Returns 0 when done; else the failing FMI status, with *failed_op the op index and *steps_done the
 * number of communication steps completed before it (rows of those steps are written). */
int ambex_run(const Op *ops, int n_ops, long first_step, long n_steps, double t0, double h,
              const double *const *record, int n_record, int decimation, double *rows,
              long *steps_done, int *failed_op)
{
    long k;
    int i, status;
    long row = 0;
    for (k = 0; k < n_steps; ++k) {
        const double t = t0 + (double)(first_step + k) * h;
        for (i = 0; i < n_ops; ++i) {
            const Op *op = &ops[i];
            switch (op->kind) {
            case OP_DO_STEP:
                status = ((do_step_fn)op->fn)(op->component, t + op->t_offset, op->step, 1);
                break;
            case OP_GET_REAL:
                status = ((get_real_fn)op->fn)(op->component, op->vr, (size_t)op->n, op->values);
                break;
            case OP_SET_REAL:
                status = ((set_real_fn)op->fn)(op->component, op->vr, (size_t)op->n, op->values);
                break;
            case OP_COPY:
                *op->dst = *op->src;
                status = 0;
                break;
            case OP_MEAN:
                *op->dst = 0.5 * (*op->src + *op->src2);
                status = 0;
                break;
            default:
                status = 4;
            }
            if (status > 1) {
                *steps_done = k;
                *failed_op = i;
                return status;
            }
        }
        if ((first_step + k + 1) % decimation == 0) {
            double *r = rows + row * (long)(n_record + 1);
            r[0] = t0 + (double)(first_step + k + 1) * h;
            for (i = 0; i < n_record; ++i)
                r[i + 1] = *record[i];
            ++row;
        }
    }
    *steps_done = n_steps;
    *failed_op = -1;
    return 0;
}
