/*
 * A minimal FMI 2.0 and FMI 3.0 co-simulation master in plain C99, written against the
 * standards' C APIs alone (no code of this project): it loads the binaries of unzipped FMUs
 * with dlopen or LoadLibrary, reads the version, the GUID (instantiation token) and value
 * references from their modelDescription.xml, flies them, and prints every sample as CSV with
 * 17 significant digits (an exact round trip). The tests build it natively, for win64 (run
 * under wine) and for aarch64 (run under qemu-aarch64) and hold its output to the golden files
 * value for value.
 *
 *   master loop  PLANT_DIR CONTROLLER_DIR [options]   the closed loop, Gauss-Seidel order:
 *                read the plant, set the controller's inputs, read its command, set it on
 *                the plant, step the plant, step the controller
 *   master plant PLANT_DIR THRUST_CSV [options]        the plant alone under a thrust table
 *                (t,T_vf,T_vr rows; each row held from its time to the next row's)
 *
 * options: --duration T (120), --dt H (0.1), --plant NAME=VALUE, --controller NAME=VALUE
 *          (parameters, set before initialisation; repeatable), --true-depth-pitch (feed the
 *          controller the true z and theta instead of the sensor's), --z-ref Z (1), --theta-ref
 *          TH (0)
 */
/* realpath (POSIX) with -std=c99. */
#define _XOPEN_SOURCE 700
/* mingw-w64's own printf and strtod (C99, correctly rounded), not the C runtime DLL's. */
#define __USE_MINGW_ANSI_STDIO 1
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#if defined(__MINGW32__)
#define strtod __mingw_strtod
#endif

#include <stdbool.h>
#include <stdint.h>

/* The binaries/ folder of this platform in each version (FMI 2.0 names no aarch64 folder). */
#ifdef _WIN32
#include <windows.h>
#define LIBRARY_SUFFIX ".dll"
#define PLATFORM_FOLDER_2 "win64"
#define PLATFORM_FOLDER_3 "x86_64-windows"
#else
#include <dlfcn.h>
#define LIBRARY_SUFFIX ".so"
#if defined(__aarch64__)
#define PLATFORM_FOLDER_2 NULL
#define PLATFORM_FOLDER_3 "aarch64-linux"
#else
#define PLATFORM_FOLDER_2 "linux64"
#define PLATFORM_FOLDER_3 "x86_64-linux"
#endif
#endif

/* The FMI 2.0 types and function signatures this master calls (FMI 2.0.4, section 2.1). */
typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef const char *fmi2String;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef struct {
    void (*logger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

typedef fmi2Component (*Instantiate)(fmi2String, fmi2Type, fmi2String, fmi2String,
                                     const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
typedef fmi2Status (*SetupExperiment)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real);
typedef fmi2Status (*Simple)(fmi2Component);
typedef void (*FreeInstance)(fmi2Component);
typedef fmi2Status (*SetReal)(fmi2Component, const fmi2ValueReference *, size_t, const fmi2Real *);
typedef fmi2Status (*GetReal)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Real *);
typedef fmi2Status (*SetInteger)(fmi2Component, const fmi2ValueReference *, size_t, const fmi2Integer *);
typedef fmi2Status (*GetInteger)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Integer *);
typedef fmi2Status (*DoStep)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);

/* The FMI 3.0 types and function signatures this master calls (FMI 3.0, section 2.2). The
   status values are FMI 2.0's (fmi3OK = 0 … fmi3Fatal = 4). */
typedef void *fmi3Instance;
typedef uint32_t fmi3ValueReference;
typedef void (*fmi3LogMessageCallback)(void *env, int status, const char *category, const char *message);
typedef fmi3Instance (*Instantiate3)(const char *, const char *, const char *, bool, bool, bool, bool,
                                     const fmi3ValueReference *, size_t, void *, fmi3LogMessageCallback, void *);
typedef int (*EnterInitialization3)(fmi3Instance, bool, double, double, bool, double);
typedef int (*SetFloat64)(fmi3Instance, const fmi3ValueReference *, size_t, const double *, size_t);
typedef int (*GetFloat64)(fmi3Instance, const fmi3ValueReference *, size_t, double *, size_t);
typedef int (*SetInt32)(fmi3Instance, const fmi3ValueReference *, size_t, const int32_t *, size_t);
typedef int (*GetInt32)(fmi3Instance, const fmi3ValueReference *, size_t, int32_t *, size_t);
typedef int (*SetInt64)(fmi3Instance, const fmi3ValueReference *, size_t, const int64_t *, size_t);
typedef int (*SetUInt64)(fmi3Instance, const fmi3ValueReference *, size_t, const uint64_t *, size_t);
typedef int (*DoStep3)(fmi3Instance, double, double, bool, bool *, bool *, bool *, double *);

static void fail(const char *format, ...) {
    va_list args;
    va_start(args, format);
    fputs("master: ", stderr);
    vfprintf(stderr, format, args);
    fputc('\n', stderr);
    va_end(args);
    exit(1);
}

/* The message is a printf format with its arguments (FMI 2.0 §2.1.5). */
static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env;
    fprintf(stderr, "[%s] %s (status %d): ", instance ? instance : "?", category ? category : "", (int)status);
    if (message) {
        va_list args;
        va_start(args, message);
        vfprintf(stderr, message, args);
        va_end(args);
    }
    fputc('\n', stderr);
}

static char *read_file(const char *path) {
    FILE *f = fopen(path, "rb");
    if (!f) fail("cannot open %s", path);
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *text = malloc((size_t)n + 1);
    if (!text || fread(text, 1, (size_t)n, f) != (size_t)n) fail("cannot read %s", path);
    text[n] = '\0';
    fclose(f);
    return text;
}

/* The value of attribute `name` in the element starting at `element` (up to its '>'). */
static int attribute(const char *element, const char *name, char *value, size_t size) {
    const char *end = strchr(element, '>');
    char pattern[64];
    snprintf(pattern, sizeof pattern, " %s=\"", name);
    const char *at = strstr(element, pattern);
    if (!at || (end && at > end)) return 0;
    at += strlen(pattern);
    const char *close = strchr(at, '"');
    if (!close || (size_t)(close - at) >= size) return 0;
    memcpy(value, at, (size_t)(close - at));
    value[close - at] = '\0';
    return 1;
}

typedef struct {
    int version; /* 2 or 3 */
    char dir[1024];
    char *xml;
    char guid[128];
    char identifier[128];
    void *library;
    fmi2Component instance;
    /* FMI 2.0 */
    Instantiate instantiate;
    SetupExperiment setup_experiment;
    Simple enter_initialization, exit_initialization, terminate;
    FreeInstance free_instance;
    SetReal set_real;
    GetReal get_real;
    SetInteger set_integer;
    GetInteger get_integer;
    DoStep do_step;
    /* FMI 3.0 (exit_initialization, terminate and free_instance have FMI 2.0's shapes) */
    Instantiate3 instantiate3;
    EnterInitialization3 enter_initialization3;
    SetFloat64 set_float64;
    GetFloat64 get_float64;
    SetInt32 set_int32;
    GetInt32 get_int32;
    SetInt64 set_int64;
    SetUInt64 set_uint64;
    DoStep3 do_step3;
} Fmu;

/* The type of a variable, by its element: FMI 2.0's child of <ScalarVariable>, FMI 3.0's
   variable element itself. */
typedef enum { TYPE_REAL, TYPE_INTEGER, TYPE_ENUMERATION, TYPE_UINT64, TYPE_OTHER } Type;

/* The value reference of variable `name` and its type. */
static fmi2ValueReference reference(const Fmu *fmu, const char *name, Type *type) {
    char pattern[160];
    snprintf(pattern, sizeof pattern, " name=\"%s\"", name);
    const char *at = fmu->xml;
    while ((at = strchr(at, '<')) != NULL) {
        const char *found = strstr(at, pattern);
        const char *end = strchr(at, '>');
        if (found && end && found < end && at[1] != '/' && at[1] != '?') {
            char vr[32];
            if (!attribute(at, "valueReference", vr, sizeof vr)) fail("%s: no valueReference", name);
            const char *element = at + 1;
            if (fmu->version == 2) {
                element = end + 1;
                while (*element == ' ' || *element == '\n' || *element == '\r' || *element == '\t') element++;
                element++; /* past '<' */
            }
            if (type) {
                *type = strncmp(element, "Real", 4) == 0 || strncmp(element, "Float64", 7) == 0 ? TYPE_REAL
                        : strncmp(element, "Integer", 7) == 0 || strncmp(element, "Int32", 5) == 0 ? TYPE_INTEGER
                        : strncmp(element, "Enumeration", 11) == 0                                 ? TYPE_ENUMERATION
                        : strncmp(element, "UInt64", 6) == 0                                        ? TYPE_UINT64
                                                                                                    : TYPE_OTHER;
            }
            return (fmi2ValueReference)strtoul(vr, NULL, 10);
        }
        at += 1;
    }
    fail("%s has no variable %s", fmu->identifier, name);
    return 0;
}

static void *symbol(Fmu *fmu, const char *name) {
#ifdef _WIN32
    void *f = (void *)GetProcAddress((HMODULE)fmu->library, name);
#else
    void *f = dlsym(fmu->library, name);
#endif
    if (!f) fail("%s exports no %s", fmu->identifier, name);
    return f;
}

static void load(Fmu *fmu, const char *dir) {
    char path[2048];
    /* An absolute path, with forward slashes: the resource location is a file URI. */
#ifdef _WIN32
    if (!_fullpath(fmu->dir, dir, sizeof fmu->dir)) fail("cannot resolve %s", dir);
    for (char *c = fmu->dir; *c; c++)
        if (*c == '\\') *c = '/';
#else
    if (!realpath(dir, path) || strlen(path) >= sizeof fmu->dir) fail("cannot resolve %s", dir);
    snprintf(fmu->dir, sizeof fmu->dir, "%s", path);
#endif
    snprintf(path, sizeof path, "%s/modelDescription.xml", dir);
    fmu->xml = read_file(path);
    const char *root = strstr(fmu->xml, "<fmiModelDescription");
    const char *cs = strstr(fmu->xml, "<CoSimulation");
    char version[16];
    if (!root || !attribute(root, "fmiVersion", version, sizeof version)) fail("%s: no fmiVersion", path);
    fmu->version = version[0] == '3' ? 3 : 2;
    const char *token = fmu->version == 3 ? "instantiationToken" : "guid";
    if (!attribute(root, token, fmu->guid, sizeof fmu->guid)) fail("%s: no %s", path, token);
    if (!cs || !attribute(cs, "modelIdentifier", fmu->identifier, sizeof fmu->identifier))
        fail("%s: no co-simulation model identifier", path);
    const char *folder = fmu->version == 3 ? PLATFORM_FOLDER_3 : PLATFORM_FOLDER_2;
    if (!folder) fail("FMI %s names no binaries folder for this platform", version);
    snprintf(path, sizeof path, "%s/binaries/%s/%s%s", dir, folder, fmu->identifier, LIBRARY_SUFFIX);
#ifdef _WIN32
    fmu->library = (void *)LoadLibraryA(path);
    if (!fmu->library) fail("LoadLibrary(%s) failed with error %lu", path, (unsigned long)GetLastError());
#else
    fmu->library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!fmu->library) fail("dlopen(%s): %s", path, dlerror());
#endif
    if (fmu->version == 3) {
        fmu->instantiate3 = (Instantiate3)symbol(fmu, "fmi3InstantiateCoSimulation");
        fmu->enter_initialization3 = (EnterInitialization3)symbol(fmu, "fmi3EnterInitializationMode");
        fmu->exit_initialization = (Simple)symbol(fmu, "fmi3ExitInitializationMode");
        fmu->terminate = (Simple)symbol(fmu, "fmi3Terminate");
        fmu->free_instance = (FreeInstance)symbol(fmu, "fmi3FreeInstance");
        fmu->set_float64 = (SetFloat64)symbol(fmu, "fmi3SetFloat64");
        fmu->get_float64 = (GetFloat64)symbol(fmu, "fmi3GetFloat64");
        fmu->set_int32 = (SetInt32)symbol(fmu, "fmi3SetInt32");
        fmu->get_int32 = (GetInt32)symbol(fmu, "fmi3GetInt32");
        fmu->set_int64 = (SetInt64)symbol(fmu, "fmi3SetInt64");
        fmu->set_uint64 = (SetUInt64)symbol(fmu, "fmi3SetUInt64");
        fmu->do_step3 = (DoStep3)symbol(fmu, "fmi3DoStep");
        return;
    }
    fmu->instantiate = (Instantiate)symbol(fmu, "fmi2Instantiate");
    fmu->setup_experiment = (SetupExperiment)symbol(fmu, "fmi2SetupExperiment");
    fmu->enter_initialization = (Simple)symbol(fmu, "fmi2EnterInitializationMode");
    fmu->exit_initialization = (Simple)symbol(fmu, "fmi2ExitInitializationMode");
    fmu->terminate = (Simple)symbol(fmu, "fmi2Terminate");
    fmu->free_instance = (FreeInstance)symbol(fmu, "fmi2FreeInstance");
    fmu->set_real = (SetReal)symbol(fmu, "fmi2SetReal");
    fmu->get_real = (GetReal)symbol(fmu, "fmi2GetReal");
    fmu->set_integer = (SetInteger)symbol(fmu, "fmi2SetInteger");
    fmu->get_integer = (GetInteger)symbol(fmu, "fmi2GetInteger");
    fmu->do_step = (DoStep)symbol(fmu, "fmi2DoStep");
}

static void check(const Fmu *fmu, fmi2Status status, const char *call) {
    if (status != fmi2OK) fail("%s: %s returned %d", fmu->identifier, call, (int)status);
}

static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

/* FMI 3.0's logger: the message as it is; the environment is the instance's name. */
static void logger3(void *env, int status, const char *category, const char *message) {
    fprintf(stderr, "[%s] %s (status %d): %s\n", env ? (const char *)env : "?", category ? category : "",
            status, message ? message : "");
}

/* The calls the loops make, in either version. */
static void set_reals(const Fmu *fmu, const fmi2ValueReference *vr, size_t n, const double *v) {
    if (fmu->version == 3)
        check(fmu, (fmi2Status)fmu->set_float64(fmu->instance, vr, n, v, n), "fmi3SetFloat64");
    else
        check(fmu, fmu->set_real(fmu->instance, vr, n, v), "fmi2SetReal");
}

static void get_reals(const Fmu *fmu, const fmi2ValueReference *vr, size_t n, double *v) {
    if (fmu->version == 3)
        check(fmu, (fmi2Status)fmu->get_float64(fmu->instance, vr, n, v, n), "fmi3GetFloat64");
    else
        check(fmu, fmu->get_real(fmu->instance, vr, n, v), "fmi2GetReal");
}

static int get_count(const Fmu *fmu, fmi2ValueReference vr) {
    if (fmu->version == 3) {
        int32_t v;
        check(fmu, (fmi2Status)fmu->get_int32(fmu->instance, &vr, 1, &v, 1), "fmi3GetInt32");
        return (int)v;
    }
    fmi2Integer v;
    check(fmu, fmu->get_integer(fmu->instance, &vr, 1, &v), "fmi2GetInteger");
    return (int)v;
}

static void step(const Fmu *fmu, double t, double h) {
    if (fmu->version == 3) {
        bool event = true, terminate = true, early = true;
        double reached = 0.0;
        check(fmu, (fmi2Status)fmu->do_step3(fmu->instance, t, h, true, &event, &terminate, &early, &reached),
              "fmi3DoStep");
        if (event || terminate || early || reached != t + h)
            fail("%s: fmi3DoStep from %g returned event %d, terminate %d, early %d, at %.17g", fmu->identifier, t,
                 event, terminate, early, reached);
    } else {
        check(fmu, fmu->do_step(fmu->instance, t, h, 1), "fmi2DoStep");
    }
}

/* Instantiates, sets the NAME=VALUE parameters and initialises at t = 0. */
static void start(Fmu *fmu, const char *instance_name, char **parameters, int n_parameters) {
    if (fmu->version == 3) {
        char resources[1100];
        snprintf(resources, sizeof resources, "%s/resources/", fmu->dir);
        fmu->instance = fmu->instantiate3(instance_name, fmu->guid, resources, false, false, false, false, NULL, 0,
                                          (void *)instance_name, logger3, NULL);
        if (!fmu->instance) fail("%s: fmi3InstantiateCoSimulation returned NULL", fmu->identifier);
    } else {
        char uri[1100];
        snprintf(uri, sizeof uri, "file://%s%s/resources", fmu->dir[0] == '/' ? "" : "/", fmu->dir);
        fmu->instance = fmu->instantiate(instance_name, fmi2CoSimulation, fmu->guid, uri, &callbacks, 0, 0);
        if (!fmu->instance) fail("%s: fmi2Instantiate returned NULL", fmu->identifier);
        check(fmu, fmu->setup_experiment(fmu->instance, 0, 0.0, 0.0, 0, 0.0), "fmi2SetupExperiment");
    }
    for (int i = 0; i < n_parameters; i++) {
        char name[128];
        const char *eq = strchr(parameters[i], '=');
        if (!eq || (size_t)(eq - parameters[i]) >= sizeof name) fail("%s is not NAME=VALUE", parameters[i]);
        memcpy(name, parameters[i], (size_t)(eq - parameters[i]));
        name[eq - parameters[i]] = '\0';
        Type type = TYPE_OTHER;
        fmi2ValueReference vr = reference(fmu, name, &type);
        if (type == TYPE_REAL) {
            fmi2Real v = strtod(eq + 1, NULL);
            set_reals(fmu, &vr, 1, &v);
        } else if (fmu->version == 2) {
            /* FMI 2.0 sets an Enumeration with fmi2SetInteger. */
            fmi2Integer v = (fmi2Integer)strtol(eq + 1, NULL, 10);
            check(fmu, fmu->set_integer(fmu->instance, &vr, 1, &v), "fmi2SetInteger");
        } else if (type == TYPE_ENUMERATION) {
            int64_t v = strtoll(eq + 1, NULL, 10);
            check(fmu, (fmi2Status)fmu->set_int64(fmu->instance, &vr, 1, &v, 1), "fmi3SetInt64");
        } else if (type == TYPE_UINT64) {
            uint64_t v = strtoull(eq + 1, NULL, 10);
            check(fmu, (fmi2Status)fmu->set_uint64(fmu->instance, &vr, 1, &v, 1), "fmi3SetUInt64");
        } else if (type == TYPE_INTEGER) {
            int32_t v = (int32_t)strtol(eq + 1, NULL, 10);
            check(fmu, (fmi2Status)fmu->set_int32(fmu->instance, &vr, 1, &v, 1), "fmi3SetInt32");
        } else {
            fail("%s: parameter %s has a type this master does not set", fmu->identifier, name);
        }
    }
    if (fmu->version == 3) {
        check(fmu, (fmi2Status)fmu->enter_initialization3(fmu->instance, false, 0.0, 0.0, false, 0.0),
              "fmi3EnterInitializationMode");
    } else {
        check(fmu, fmu->enter_initialization(fmu->instance), "fmi2EnterInitializationMode");
    }
    check(fmu, fmu->exit_initialization(fmu->instance), "ExitInitializationMode");
}

static void stop(Fmu *fmu) {
    check(fmu, fmu->terminate(fmu->instance), "Terminate");
    fmu->free_instance(fmu->instance);
}

static void print_real(double v) {
    printf(",%.17g", v);
}

typedef struct {
    double duration, dt, z_ref, theta_ref;
    int true_depth_pitch;
    char *plant_parameters[32], *controller_parameters[32];
    int n_plant, n_controller;
} Options;

static void closed_loop(Fmu *plant, Fmu *controller, const Options *o) {
    static const char *plant_outputs[] = {"z", "w", "theta", "q", "z_meas", "theta_meas"};
    static const char *controller_inputs[] = {"z_meas", "theta_meas", "w_meas", "q_meas", "z_ref", "theta_ref"};
    static const char *commands[] = {"T_vf", "T_vr", "dT_vf", "dT_vr"};
    fmi2ValueReference y_vr[6], u_vr[6], cmd_vr[4], thrust_vr[2], iterations_vr;
    for (int i = 0; i < 6; i++) y_vr[i] = reference(plant, plant_outputs[i], NULL);
    for (int i = 0; i < 6; i++) u_vr[i] = reference(controller, controller_inputs[i], NULL);
    for (int i = 0; i < 4; i++) cmd_vr[i] = reference(controller, commands[i], NULL);
    thrust_vr[0] = reference(plant, "T_vf", NULL);
    thrust_vr[1] = reference(plant, "T_vr", NULL);
    iterations_vr = reference(controller, "qp_iterations", NULL);
    start(plant, "plant", (char **)o->plant_parameters, o->n_plant);
    start(controller, "controller", (char **)o->controller_parameters, o->n_controller);
    printf("t,z,w,theta,q,z_meas,theta_meas,z_ref,theta_ref,T_vf,T_vr,dT_vf,dT_vr,qp_iterations\n");
    long n = lround(o->duration / o->dt);
    for (long k = 0; k <= n; k++) {
        double t = (double)k * o->dt;
        fmi2Real y[6], u[6], cmd[4];
        get_reals(plant, y_vr, 6, y);
        u[0] = o->true_depth_pitch ? y[0] : y[4];
        u[1] = o->true_depth_pitch ? y[2] : y[5];
        u[2] = y[1];
        u[3] = y[3];
        u[4] = o->z_ref;
        u[5] = o->theta_ref;
        set_reals(controller, u_vr, 6, u);
        get_reals(controller, cmd_vr, 4, cmd);
        int iterations = get_count(controller, iterations_vr);
        printf("%.17g", t);
        for (int i = 0; i < 6; i++) print_real(y[i]);
        print_real(o->z_ref);
        print_real(o->theta_ref);
        for (int i = 0; i < 4; i++) print_real(cmd[i]);
        printf(",%d\n", iterations);
        if (k == n) break;
        set_reals(plant, thrust_vr, 2, cmd);
        step(plant, t, o->dt);
        step(controller, t, o->dt);
    }
    stop(plant);
    stop(controller);
}

static void plant_alone(Fmu *plant, const char *table_path, const Options *o) {
    static const char *plant_outputs[] = {"z", "w", "theta", "q", "z_meas", "theta_meas"};
    double table[256][3];
    int rows = 0;
    char *text = read_file(table_path);
    char *line = strtok(text, "\n");
    for (line = strtok(NULL, "\n"); line && rows < 256; line = strtok(NULL, "\n")) {
        if (sscanf(line, "%lf,%lf,%lf", &table[rows][0], &table[rows][1], &table[rows][2]) == 3) rows++;
    }
    if (rows == 0 || table[0][0] != 0.0) fail("%s: the first row must be at t = 0", table_path);
    fmi2ValueReference y_vr[6], thrust_vr[2];
    for (int i = 0; i < 6; i++) y_vr[i] = reference(plant, plant_outputs[i], NULL);
    thrust_vr[0] = reference(plant, "T_vf", NULL);
    thrust_vr[1] = reference(plant, "T_vr", NULL);
    start(plant, "plant", (char **)o->plant_parameters, o->n_plant);
    printf("t,T_vf,T_vr,z,w,theta,q,z_meas,theta_meas\n");
    long n = lround(o->duration / o->dt);
    for (long k = 0; k <= n; k++) {
        double t = (double)k * o->dt;
        int row = 0;
        /* The last row at or before t; a row's time counts as reached within 1e-9 s. */
        while (row + 1 < rows && table[row + 1][0] <= t + 1e-9) row++;
        fmi2Real thrust[2] = {table[row][1], table[row][2]}, y[6];
        get_reals(plant, y_vr, 6, y);
        printf("%.17g", t);
        print_real(thrust[0]);
        print_real(thrust[1]);
        for (int i = 0; i < 6; i++) print_real(y[i]);
        printf("\n");
        if (k == n) break;
        set_reals(plant, thrust_vr, 2, thrust);
        step(plant, t, o->dt);
    }
    stop(plant);
    free(text);
}

int main(int argc, char **argv) {
    if (argc < 4) fail("usage: master loop PLANT_DIR CONTROLLER_DIR [options] | master plant PLANT_DIR THRUST_CSV [options]");
    Options o = {120.0, 0.1, 1.0, 0.0, 0, {0}, {0}, 0, 0};
    for (int i = 4; i < argc; i++) {
        const char *a = argv[i];
        const char *value = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(a, "--true-depth-pitch") == 0) {
            o.true_depth_pitch = 1;
            continue;
        }
        if (!value) fail("%s needs a value", a);
        if (strcmp(a, "--duration") == 0) o.duration = strtod(value, NULL);
        else if (strcmp(a, "--dt") == 0) o.dt = strtod(value, NULL);
        else if (strcmp(a, "--z-ref") == 0) o.z_ref = strtod(value, NULL);
        else if (strcmp(a, "--theta-ref") == 0) o.theta_ref = strtod(value, NULL);
        else if (strcmp(a, "--plant") == 0 && o.n_plant < 32) o.plant_parameters[o.n_plant++] = argv[i + 1];
        else if (strcmp(a, "--controller") == 0 && o.n_controller < 32) o.controller_parameters[o.n_controller++] = argv[i + 1];
        else fail("unknown option %s", a);
        i++;
    }
    Fmu plant = {0}, controller = {0};
    load(&plant, argv[2]);
    if (strcmp(argv[1], "loop") == 0) {
        load(&controller, argv[3]);
        closed_loop(&plant, &controller, &o);
    } else if (strcmp(argv[1], "plant") == 0) {
        plant_alone(&plant, argv[3], &o);
    } else {
        fail("unknown mode %s", argv[1]);
    }
    return 0;
}
