/* What every raw C FMI driver in fmus/tests shares, on Linux and on Windows: loading the
 * FMU's binary (dlopen/dlsym on Linux, LoadLibrary/GetProcAddress on Windows, behind the
 * dyn_* shim; static inline, so a driver that uses only some draws no warning) and value
 * references read from the model description. */
#ifndef FMUS_TESTS_DRIVER_COMMON_H
#define FMUS_TESTS_DRIVER_COMMON_H

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#include <windows.h>
typedef HMODULE DynLib;
/* the FMU's binary folder and file suffix on this platform, FMI 2 and FMI 3 */
#define FMI2_PLATFORM "win64"
#define FMI3_PLATFORM "x86_64-windows"
#define DYN_SUFFIX ".dll"
static inline DynLib dyn_open(const char *path) {
    char buf[4096];
    snprintf(buf, sizeof buf, "%s", path);
    for (char *p = buf; *p; p++)
        if (*p == '/') *p = '\\'; /* LoadLibrary wants backslashes */
    return LoadLibraryA(buf);
}
/* via void *: GetProcAddress returns FARPROC, the caller casts to the FMI function type */
static inline void *dyn_sym(DynLib lib, const char *name) { return (void *)GetProcAddress(lib, name); }
static inline void dyn_close(DynLib lib) { FreeLibrary(lib); }
static inline void dyn_report(const char *path) {
    fprintf(stderr, "LoadLibrary(%s) failed: error %lu\n", path, (unsigned long)GetLastError());
}
#else
#include <dlfcn.h>
typedef void *DynLib;
#define FMI2_PLATFORM "linux64"
#define FMI3_PLATFORM "x86_64-linux"
#define DYN_SUFFIX ".so"
static inline DynLib dyn_open(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static inline void *dyn_sym(DynLib lib, const char *name) { return dlsym(lib, name); }
static inline void dyn_close(DynLib lib) { dlclose(lib); }
static inline void dyn_report(const char *path) { fprintf(stderr, "dlopen(%s): %s\n", path, dlerror()); }
#endif

/* the binary of the unzipped FMU at `dir`, <dir>/binaries/<platform>/<model><DYN_SUFFIX>,
 * loaded; NULL (and the loader's reason on stderr) if it cannot be */
static inline DynLib dyn_open_fmu(const char *dir, const char *platform, const char *model) {
    char path[4096];
    snprintf(path, sizeof path, "%s/binaries/%s/%s%s", dir, platform, model, DYN_SUFFIX);
    DynLib lib = dyn_open(path);
    if (!lib) dyn_report(path);
    return lib;
}

/* the value reference of a variable, from the model description (FMI 2 or 3, one variable
 * per line as fmus/core/describe.c writes it); exits if there is none */
static inline unsigned vref(const char *dir, const char *name) {
    char md[4096], key[256], line[4096];
    snprintf(md, sizeof md, "%s/modelDescription.xml", dir);
    snprintf(key, sizeof key, "name=\"%s\" valueReference=\"", name);
    FILE *f = fopen(md, "r");
    unsigned vr = 0;
    while (f && fgets(line, sizeof line, f)) {
        char *p = strstr(line, key);
        if (p) vr = (unsigned)strtoul(p + strlen(key), NULL, 10);
    }
    if (f) fclose(f);
    if (!vr) {
        fprintf(stderr, "no variable %s\n", name);
        exit(1);
    }
    return vr;
}

#endif
