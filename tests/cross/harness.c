/*
 * A co-simulation harness through the plain FMI C API, one source for every platform the FMUs
 * ship for: built with the native gcc, with mingw-w64 for Windows and with the aarch64 gcc, and
 * run natively, under Wine and under qemu-aarch64. Every value it prints is a C99 hex float, so
 * that two runs can be compared to the bit as text.
 *
 * It reads a job file of lines (tests/python/test_platforms.py writes them):
 *   instance <2|3> <library> <instance name> <instantiation token>
 *   start <instance> <value reference> <value>        set in initialization mode
 *   connect <instance> <vr> <instance> <vr>           output to input, before each step
 *   table <instance> <vr> ...                         the inputs that each row sets
 *   output <instance> <vr>                            a column of what is printed
 *   steps <n> <step size in s>
 *   row <value> ...                                   one per step when there is a table
 *   expect-step-error                                 the first step must fail (the panic guard)
 * Instances are numbered from 0 in the order of their lines. At step k, at t = k h, the harness
 * sets the table's row k, copies every connection in order and steps every instance in order;
 * it prints t and the outputs before the first step and after each (fmpy's order: what a step
 * computed, before the next inputs). Values are read with strtod: decimal or hex floats.
 *
 * Exit status: 0 when every call returned OK, 1 otherwise, 2 on a bad job or library.
 */
#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#include <fcntl.h>
#include <io.h>
#include <windows.h>
typedef HMODULE Library;
static Library open_library(const char *path) { return LoadLibraryA(path); }
static void *symbol(Library lib, const char *name) { return (void *)GetProcAddress(lib, name); }
static void report_open_error(const char *path) {
    fprintf(stderr, "harness: cannot load %s (error %lu)\n", path, (unsigned long)GetLastError());
}
#else
#include <dlfcn.h>
typedef void *Library;
static Library open_library(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *symbol(Library lib, const char *name) { return dlsym(lib, name); }
static void report_open_error(const char *path) {
    fprintf(stderr, "harness: cannot load %s: %s\n", path, dlerror());
}
#endif

/* The FMI 2.0 and 3.0 types and functions the harness calls (fmi2FunctionTypes.h,
 * fmi3FunctionTypes.h), declared here so that the source needs no headers. */
typedef void (*Fmi2Logger)(void *env, const char *instance, int status, const char *category,
                           const char *message, ...);
typedef struct {
    Fmi2Logger logger;
    void *(*allocate)(size_t, size_t);
    void (*release)(void *);
    void (*step_finished)(void *, int);
    void *env;
} Fmi2Callbacks;
typedef void *(*Fmi2Instantiate)(const char *, int, const char *, const char *, const Fmi2Callbacks *,
                                 int, int);
typedef int (*Fmi2Setup)(void *, int, double, double, int, double);
typedef int (*Fmi2Call)(void *);
typedef int (*Fmi2Reals)(void *, const uint32_t *, size_t, double *);
typedef int (*Fmi2SetReals)(void *, const uint32_t *, size_t, const double *);
typedef int (*Fmi2DoStep)(void *, double, double, int);
typedef void (*Fmi2Free)(void *);

typedef void (*Fmi3Logger)(void *env, int status, const char *category, const char *message);
typedef void *(*Fmi3Instantiate)(const char *, const char *, const char *, bool, bool, bool, bool,
                                 const uint32_t *, size_t, void *, Fmi3Logger, void *);
typedef int (*Fmi3EnterInit)(void *, bool, double, double, bool, double);
typedef int (*Fmi3Call)(void *);
typedef int (*Fmi3Floats)(void *, const uint32_t *, size_t, double *, size_t);
typedef int (*Fmi3SetFloats)(void *, const uint32_t *, size_t, const double *, size_t);
typedef int (*Fmi3DoStep)(void *, double, double, bool, bool *, bool *, bool *, double *);
typedef void (*Fmi3Free)(void *);

#define MAX_INSTANCES 4
#define MAX_ITEMS 64
#define MAX_LINE 65536

typedef struct {
    int version;
    void *handle;
    Fmi2Reals get2;
    Fmi2SetReals set2;
    Fmi2DoStep step2;
    Fmi2Call exit2;
    Fmi2Call terminate2;
    Fmi2Free free2;
    Fmi3Floats get3;
    Fmi3SetFloats set3;
    Fmi3DoStep step3;
    Fmi3Call exit3;
    Fmi3Call terminate3;
    Fmi3Free free3;
} Instance;

typedef struct {
    int inst;
    uint32_t vr;
} Ref;

static int logged_errors = 0;
static int internal_errors = 0;

static void note_message(int status, const char *message) {
    fprintf(stderr, "harness: FMU says (status %d): %s\n", status, message);
    if (status >= 3) logged_errors++;
    if (strstr(message, "internal error")) internal_errors++;
}

static void logger2(void *env, const char *instance, int status, const char *category,
                    const char *message, ...) {
    char text[4096];
    va_list args;
    (void)env;
    (void)instance;
    (void)category;
    va_start(args, message);
    vsnprintf(text, sizeof text, message, args);
    va_end(args);
    note_message(status, text);
}

static void logger3(void *env, int status, const char *category, const char *message) {
    (void)env;
    (void)category;
    note_message(status, message);
}

static void *need(Library lib, const char *name) {
    void *f = symbol(lib, name);
    if (!f) {
        fprintf(stderr, "harness: the library has no %s\n", name);
        exit(2);
    }
    return f;
}

static Fmi2Callbacks callbacks2 = {logger2, calloc, free, NULL, NULL};

static void instantiate(Instance *in, int version, const char *path, const char *name,
                        const char *token) {
    Library lib = open_library(path);
    if (!lib) {
        report_open_error(path);
        exit(2);
    }
    in->version = version;
    if (version == 2) {
        Fmi2Instantiate inst = (Fmi2Instantiate)need(lib, "fmi2Instantiate");
        in->get2 = (Fmi2Reals)need(lib, "fmi2GetReal");
        in->set2 = (Fmi2SetReals)need(lib, "fmi2SetReal");
        in->step2 = (Fmi2DoStep)need(lib, "fmi2DoStep");
        in->exit2 = (Fmi2Call)need(lib, "fmi2ExitInitializationMode");
        in->terminate2 = (Fmi2Call)need(lib, "fmi2Terminate");
        in->free2 = (Fmi2Free)need(lib, "fmi2FreeInstance");
        in->handle = inst(name, 1, token, "file:///", &callbacks2, 0, 0);
        if (!in->handle) goto failed;
        if (((Fmi2Setup)need(lib, "fmi2SetupExperiment"))(in->handle, 0, 0.0, 0.0, 0, 0.0) != 0)
            goto failed;
        if (((Fmi2Call)need(lib, "fmi2EnterInitializationMode"))(in->handle) != 0) goto failed;
    } else {
        Fmi3Instantiate inst = (Fmi3Instantiate)need(lib, "fmi3InstantiateCoSimulation");
        in->get3 = (Fmi3Floats)need(lib, "fmi3GetFloat64");
        in->set3 = (Fmi3SetFloats)need(lib, "fmi3SetFloat64");
        in->step3 = (Fmi3DoStep)need(lib, "fmi3DoStep");
        in->exit3 = (Fmi3Call)need(lib, "fmi3ExitInitializationMode");
        in->terminate3 = (Fmi3Call)need(lib, "fmi3Terminate");
        in->free3 = (Fmi3Free)need(lib, "fmi3FreeInstance");
        in->handle = inst(name, token, NULL, false, false, false, false, NULL, 0, NULL, logger3,
                          NULL);
        if (!in->handle) goto failed;
        if (((Fmi3EnterInit)need(lib, "fmi3EnterInitializationMode"))(in->handle, false, 0.0, 0.0,
                                                                       false, 0.0) != 0)
            goto failed;
    }
    return;
failed:
    fprintf(stderr, "harness: instantiating %s failed\n", path);
    exit(1);
}

static int get(Instance *in, uint32_t vr, double *value) {
    return in->version == 2 ? in->get2(in->handle, &vr, 1, value)
                            : in->get3(in->handle, &vr, 1, value, 1);
}

static int set(Instance *in, uint32_t vr, double value) {
    return in->version == 2 ? in->set2(in->handle, &vr, 1, &value)
                            : in->set3(in->handle, &vr, 1, &value, 1);
}

static int step(Instance *in, double t, double h) {
    if (in->version == 2) return in->step2(in->handle, t, h, 1);
    bool event = false, terminate = false, early = false;
    double last = t;
    return in->step3(in->handle, t, h, true, &event, &terminate, &early, &last);
}

/* The next word of the line at *cursor (NULL at its end); strtok_r is not in every C library.
 */
static char *next_word(char **cursor) {
    char *p = *cursor;
    while (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n') p++;
    if (!*p) return NULL;
    char *word = p;
    while (*p && *p != ' ' && *p != '\t' && *p != '\r' && *p != '\n') p++;
    if (*p) *p++ = '\0';
    *cursor = p;
    return word;
}

/* The next word as a number; a missing one makes the job bad. */
static char *need_word(char **cursor) {
    char *word = next_word(cursor);
    if (!word) {
        fprintf(stderr, "harness: a job line ends too early\n");
        exit(2);
    }
    return word;
}

static int get(Instance *in, uint32_t vr, double *value);
static void check(int status, const char *what);

/* One line: t and the outputs, in C99 hex floats. */
static void print_outputs(Instance *instances, const Ref *outputs, int n_out, double t) {
    printf("%a", t);
    for (int j = 0; j < n_out; j++) {
        double value;
        check(get(&instances[outputs[j].inst], outputs[j].vr, &value), "an output");
        printf(" %a", value);
    }
    printf("\n");
}

static void check(int status, const char *what) {
    if (status != 0) {
        fprintf(stderr, "harness: %s returned status %d\n", what, status);
        exit(1);
    }
}

int main(int argc, char **argv) {
    if (argc != 2) {
        fprintf(stderr, "usage: harness JOB\n");
        return 2;
    }
#ifdef _WIN32
    /* "\n", not "\r\n": the output compares as text with the other platforms'. */
    _setmode(_fileno(stdout), _O_BINARY);
#endif
    FILE *job = fopen(argv[1], "r");
    if (!job) {
        fprintf(stderr, "harness: cannot open %s\n", argv[1]);
        return 2;
    }
    static char line[MAX_LINE];
    static Instance instances[MAX_INSTANCES];
    static Ref connections[MAX_ITEMS][2], table[MAX_ITEMS], outputs[MAX_ITEMS];
    static double *rows = NULL;
    int n_inst = 0, n_conn = 0, n_table = 0, n_out = 0, n_rows = 0, expect_error = 0;
    long n_steps = 0;
    double h = 0.0;

    while (fgets(line, sizeof line, job)) {
        char *cursor = line, *word = next_word(&cursor);
        if (!word || word[0] == '#') continue;
        if (!strcmp(word, "instance")) {
            char *version = need_word(&cursor);
            char *path = need_word(&cursor);
            char *name = need_word(&cursor);
            char *token = need_word(&cursor);
            if (!token || n_inst == MAX_INSTANCES) goto bad;
            instantiate(&instances[n_inst], atoi(version), path, name, token);
            n_inst++;
        } else if (!strcmp(word, "start")) {
            int i = atoi(need_word(&cursor));
            uint32_t vr = (uint32_t)strtoul(need_word(&cursor), NULL, 10);
            double v = strtod(need_word(&cursor), NULL);
            if (i < 0 || i >= n_inst) goto bad;
            check(set(&instances[i], vr, v), "setting a start value");
        } else if (!strcmp(word, "connect")) {
            if (n_conn == MAX_ITEMS) goto bad;
            for (int side = 0; side < 2; side++) {
                connections[n_conn][side].inst = atoi(need_word(&cursor));
                connections[n_conn][side].vr =
                    (uint32_t)strtoul(need_word(&cursor), NULL, 10);
            }
            n_conn++;
        } else if (!strcmp(word, "table")) {
            int i = atoi(need_word(&cursor));
            char *vr;
            while ((vr = next_word(&cursor)) && n_table < MAX_ITEMS)
                table[n_table++] = (Ref){i, (uint32_t)strtoul(vr, NULL, 10)};
        } else if (!strcmp(word, "output")) {
            if (n_out == MAX_ITEMS) goto bad;
            outputs[n_out].inst = atoi(need_word(&cursor));
            outputs[n_out].vr = (uint32_t)strtoul(need_word(&cursor), NULL, 10);
            n_out++;
        } else if (!strcmp(word, "steps")) {
            n_steps = atol(need_word(&cursor));
            h = strtod(need_word(&cursor), NULL);
            if (n_steps <= 0 || !(h > 0.0)) goto bad;
            if (n_table > 0) rows = calloc((size_t)(n_steps * n_table), sizeof *rows);
        } else if (!strcmp(word, "row")) {
            if (!rows || n_rows >= n_steps) goto bad;
            for (int j = 0; j < n_table; j++) {
                char *v = need_word(&cursor);
                rows[n_rows * n_table + j] = strtod(v, NULL);
            }
            n_rows++;
        } else if (!strcmp(word, "expect-step-error")) {
            expect_error = 1;
        } else {
            goto bad;
        }
    }
    fclose(job);
    if (n_inst == 0 || n_steps == 0 || (n_table > 0 && n_rows != n_steps)) goto bad;

    for (int i = 0; i < n_inst; i++) {
        Instance *in = &instances[i];
        check(in->version == 2 ? in->exit2(in->handle) : in->exit3(in->handle),
              "exiting initialization mode");
    }

    for (long k = 0; k < n_steps; k++) {
        double t = (double)k * h;
        for (int j = 0; j < n_table; j++)
            check(set(&instances[table[j].inst], table[j].vr, rows[k * n_table + j]), "a table input");
        for (int c = 0; c < n_conn; c++) {
            double value;
            check(get(&instances[connections[c][0].inst], connections[c][0].vr, &value), "a connection");
            check(set(&instances[connections[c][1].inst], connections[c][1].vr, value), "a connection");
        }
        if (k == 0) print_outputs(instances, outputs, n_out, t);
        for (int i = 0; i < n_inst; i++) {
            int status = step(&instances[i], t, h);
            if (expect_error) {
                /* The injected panic must come back as Error with its message, and the instance
                 * must refuse further steps; then it is freed as usual. */
                if (status != 3 || internal_errors == 0) {
                    fprintf(stderr, "harness: the step returned %d with %d internal-error messages\n",
                            status, internal_errors);
                    return 1;
                }
                if (step(&instances[i], t, h) == 0) {
                    fprintf(stderr, "harness: a step after the internal error returned OK\n");
                    return 1;
                }
                if (instances[i].version == 2) instances[i].free2(instances[i].handle);
                else instances[i].free3(instances[i].handle);
                printf("panic caught\n");
                return 0;
            }
            check(status, "a step");
        }
        print_outputs(instances, outputs, n_out, (double)(k + 1) * h);
    }
    for (int i = 0; i < n_inst; i++) {
        Instance *in = &instances[i];
        if (in->version == 2) {
            check(in->terminate2(in->handle), "terminating");
            in->free2(in->handle);
        } else {
            check(in->terminate3(in->handle), "terminating");
            in->free3(in->handle);
        }
    }
    return logged_errors == 0 ? 0 : 1;
bad:
    fprintf(stderr, "harness: bad job file %s\n", argv[1]);
    return 2;
}
