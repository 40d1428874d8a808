/* A minimal FMI 2.0 co-simulation master for scripts/memcheck.sh: loads an FMU's shared
 * library with dlopen and runs instantiate / setup / initialize / FMU-state round trip /
 * N steps / terminate / free, CYCLES times, failing on any status other than fmi2OK and on
 * any message of status fmi2Warning or worse.
 *
 * usage: memcheck_driver LIBRARY GUID CYCLES STEPS HOLD INPUT_VRS OUTPUT_VRS
 *   INPUT_VRS, OUTPUT_VRS  comma-separated value references ("-" for none); every step
 *                          sets each input to 0.3 sin(0.05 k + i) and reads every output.
 *   HOLD                   after the cycles, instantiate and initialize HOLD more instances
 *                          and exit without freeing them (still reachable: their bytes in
 *                          use at exit measure the memory of one instance).
 *   HOLD = -1              leak one instance on purpose (lose its pointer): memcheck.sh's
 *                          check that valgrind reports a leak at all.
 */
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* fmi2TypesPlatform.h / fmi2FunctionTypes.h, the parts this driver uses. */
typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Boolean;
typedef char fmi2Byte;
typedef const char *fmi2String;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;

typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
typedef struct {
    fmi2CallbackLogger logger;
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

static fmi2Component (*fmi2Instantiate)(fmi2String, fmi2Type, fmi2String, fmi2String, const fmi2CallbackFunctions *,
                                        fmi2Boolean, fmi2Boolean);
static void (*fmi2FreeInstance)(fmi2Component);
static fmi2Status (*fmi2SetupExperiment)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real);
static fmi2Status (*fmi2EnterInitializationMode)(fmi2Component);
static fmi2Status (*fmi2ExitInitializationMode)(fmi2Component);
static fmi2Status (*fmi2Terminate)(fmi2Component);
static fmi2Status (*fmi2GetReal)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Real *);
static fmi2Status (*fmi2SetReal)(fmi2Component, const fmi2ValueReference *, size_t, const fmi2Real *);
static fmi2Status (*fmi2DoStep)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
static fmi2Status (*fmi2GetFMUstate)(fmi2Component, fmi2FMUstate *);
static fmi2Status (*fmi2SetFMUstate)(fmi2Component, fmi2FMUstate);
static fmi2Status (*fmi2FreeFMUstate)(fmi2Component, fmi2FMUstate *);
static fmi2Status (*fmi2SerializedFMUstateSize)(fmi2Component, fmi2FMUstate, size_t *);
static fmi2Status (*fmi2SerializeFMUstate)(fmi2Component, fmi2FMUstate, fmi2Byte *, size_t);
static fmi2Status (*fmi2DeSerializeFMUstate)(fmi2Component, const fmi2Byte *, size_t, fmi2FMUstate *);

static unsigned long messages_logged;
static unsigned long problems_logged;

static void logger(fmi2ComponentEnvironment environment, fmi2String instance, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    char text[4096];
    va_list arguments;
    (void)environment;
    va_start(arguments, message);
    vsnprintf(text, sizeof text, message, arguments);
    va_end(arguments);
    messages_logged++;
    if (status != fmi2OK) {
        problems_logged++;
        fprintf(stderr, "memcheck_driver: [%s] %s: %s\n", category, instance, text);
    }
}

static void fail(const char *what, int cycle, int step, fmi2Status status) {
    fprintf(stderr, "memcheck_driver: %s returned %d (cycle %d, step %d)\n", what, (int)status, cycle, step);
    exit(2);
}

#define CHECK(call, cycle, step)                                                                                  \
    do {                                                                                                          \
        fmi2Status status_ = (call);                                                                              \
        if (status_ != fmi2OK) fail(#call, (cycle), (step), status_);                                             \
    } while (0)

static void *symbol(void *library, const char *name) {
    void *address = dlsym(library, name);
    if (address == NULL) {
        fprintf(stderr, "memcheck_driver: %s: %s\n", name, dlerror());
        exit(2);
    }
    return address;
}

/* "3,4,17" → an array (the caller frees it); "-" → none. */
static fmi2ValueReference *parse_vrs(const char *text, size_t *count) {
    size_t capacity = 1;
    for (const char *p = text; *p; p++) capacity += *p == ',';
    fmi2ValueReference *vrs = calloc(capacity, sizeof *vrs);
    *count = 0;
    if (strcmp(text, "-") == 0) return vrs;
    const char *p = text;
    while (*p) {
        char *end;
        vrs[(*count)++] = (fmi2ValueReference)strtoul(p, &end, 10);
        if (end == p) {
            fprintf(stderr, "memcheck_driver: bad value reference list %s\n", text);
            exit(2);
        }
        p = *end == ',' ? end + 1 : end;
    }
    return vrs;
}

static const fmi2CallbackFunctions callbacks = {logger, NULL, NULL, NULL, NULL};
/* Externally visible, so that the compiler keeps the stores and valgrind finds the held
 * instances reachable from it. */
fmi2Component memcheck_held_instances[1024];

static fmi2Component instantiate_and_initialize(const char *guid, int cycle, double stop_time) {
    fmi2Component c = fmi2Instantiate("memcheck", fmi2CoSimulation, guid, NULL, &callbacks, 0, 0);
    if (c == NULL) fail("fmi2Instantiate", cycle, -1, fmi2Error);
    CHECK(fmi2SetupExperiment(c, 0, 0.0, 0.0, 1, stop_time), cycle, -1);
    CHECK(fmi2EnterInitializationMode(c), cycle, -1);
    CHECK(fmi2ExitInitializationMode(c), cycle, -1);
    return c;
}

int main(int argc, char **argv) {
    if (argc != 8) {
        fprintf(stderr, "usage: %s LIBRARY GUID CYCLES STEPS HOLD INPUT_VRS OUTPUT_VRS\n", argv[0]);
        return 2;
    }
    const char *guid = argv[2];
    int cycles = atoi(argv[3]), steps = atoi(argv[4]), hold = atoi(argv[5]);
    size_t n_inputs, n_outputs;
    fmi2ValueReference *inputs = parse_vrs(argv[6], &n_inputs);
    fmi2ValueReference *outputs = parse_vrs(argv[7], &n_outputs);
    fmi2Real *input_values = calloc(n_inputs + 1, sizeof(fmi2Real));
    fmi2Real *output_values = calloc(n_outputs + 1, sizeof(fmi2Real));
    const double h = 1e-3;

    void *library = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (library == NULL) {
        fprintf(stderr, "memcheck_driver: %s\n", dlerror());
        return 2;
    }
    *(void **)&fmi2Instantiate = symbol(library, "fmi2Instantiate");
    *(void **)&fmi2FreeInstance = symbol(library, "fmi2FreeInstance");
    *(void **)&fmi2SetupExperiment = symbol(library, "fmi2SetupExperiment");
    *(void **)&fmi2EnterInitializationMode = symbol(library, "fmi2EnterInitializationMode");
    *(void **)&fmi2ExitInitializationMode = symbol(library, "fmi2ExitInitializationMode");
    *(void **)&fmi2Terminate = symbol(library, "fmi2Terminate");
    *(void **)&fmi2GetReal = symbol(library, "fmi2GetReal");
    *(void **)&fmi2SetReal = symbol(library, "fmi2SetReal");
    *(void **)&fmi2DoStep = symbol(library, "fmi2DoStep");
    *(void **)&fmi2GetFMUstate = symbol(library, "fmi2GetFMUstate");
    *(void **)&fmi2SetFMUstate = symbol(library, "fmi2SetFMUstate");
    *(void **)&fmi2FreeFMUstate = symbol(library, "fmi2FreeFMUstate");
    *(void **)&fmi2SerializedFMUstateSize = symbol(library, "fmi2SerializedFMUstateSize");
    *(void **)&fmi2SerializeFMUstate = symbol(library, "fmi2SerializeFMUstate");
    *(void **)&fmi2DeSerializeFMUstate = symbol(library, "fmi2DeSerializeFMUstate");

    double checksum = 0.0;
    for (int cycle = 0; cycle < cycles; cycle++) {
        fmi2Component c = instantiate_and_initialize(guid, cycle, steps * h);

        /* An FMU-state round trip: get, serialize, deserialize, set, free both. */
        fmi2FMUstate state = NULL, copy = NULL;
        size_t size = 0;
        CHECK(fmi2GetFMUstate(c, &state), cycle, -1);
        CHECK(fmi2SerializedFMUstateSize(c, state, &size), cycle, -1);
        fmi2Byte *bytes = malloc(size);
        CHECK(fmi2SerializeFMUstate(c, state, bytes, size), cycle, -1);
        CHECK(fmi2DeSerializeFMUstate(c, bytes, size, &copy), cycle, -1);
        CHECK(fmi2SetFMUstate(c, copy), cycle, -1);
        CHECK(fmi2FreeFMUstate(c, &state), cycle, -1);
        CHECK(fmi2FreeFMUstate(c, &copy), cycle, -1);
        free(bytes);

        for (int k = 0; k < steps; k++) {
            for (size_t i = 0; i < n_inputs; i++) input_values[i] = 0.3 * sin(0.05 * k + (double)i);
            CHECK(fmi2SetReal(c, inputs, n_inputs, input_values), cycle, k);
            CHECK(fmi2GetReal(c, outputs, n_outputs, output_values), cycle, k);
            CHECK(fmi2DoStep(c, k * h, h, 1), cycle, k);
        }
        CHECK(fmi2GetReal(c, outputs, n_outputs, output_values), cycle, steps);
        for (size_t i = 0; i < n_outputs; i++) checksum += output_values[i];
        CHECK(fmi2Terminate(c), cycle, steps);
        fmi2FreeInstance(c);
    }

    if (hold < 0) {
        fmi2Component lost = instantiate_and_initialize(guid, cycles, 1.0);
        lost = NULL; /* the leak memcheck.sh expects valgrind to find */
        (void)lost;
        hold = 0;
    }
    if (hold > 1024) hold = 1024;
    for (int i = 0; i < hold; i++) memcheck_held_instances[i] = instantiate_and_initialize(guid, cycles + i, 1.0);

    free(inputs);
    free(outputs);
    free(input_values);
    free(output_values);
    if (problems_logged > 0) {
        fprintf(stderr, "memcheck_driver: %lu messages of status fmi2Warning or worse\n", problems_logged);
        return 3;
    }
    printf("memcheck_driver: %d cycles of %d steps, %d instances held, %lu messages, checksum %.17g\n", cycles, steps,
           hold, messages_logged, checksum);
    return 0;
}
