/* The master's fmi2CallbackLogger. It is C because the callback is C-variadic (printf-style),
 * which stable Rust cannot define: format here with vsnprintf, then hand the finished text to
 * the Rust sink that the component environment carries (struct hotbed_env, LogEnv in
 * src/master/fmu.rs). No global state and no exported Rust symbol. */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

typedef void (*hotbed_sink)(const void *book, const char *instance, int status,
                            const char *category, const char *message);
struct hotbed_env {
    hotbed_sink sink;
    const void *book;
};

static void hotbed_master_log(void *env, const char *instance, int status, const char *category,
                              const char *message) {
    struct hotbed_env *e = env;
    if (e != NULL && e->sink != NULL) {
        e->sink(e->book, instance, status, category, message);
    }
}

void hotbed_fmi2_logger(void *env, const char *instance, int status, const char *category,
                        const char *message, ...) {
    char stack[1024];
    va_list args;
    if (message == NULL) {
        hotbed_master_log(env, instance, status, category, "(null message)");
        return;
    }
    va_start(args, message);
    int n = vsnprintf(stack, sizeof stack, message, args);
    va_end(args);
    if (n < 0) {
        hotbed_master_log(env, instance, status, category, message);
        return;
    }
    if ((size_t)n < sizeof stack) {
        hotbed_master_log(env, instance, status, category, stack);
        return;
    }
    char *heap = malloc((size_t)n + 1);
    if (heap == NULL) {
        hotbed_master_log(env, instance, status, category, stack);
        return;
    }
    va_start(args, message);
    vsnprintf(heap, (size_t)n + 1, message, args);
    va_end(args);
    hotbed_master_log(env, instance, status, category, heap);
    free(heap);
}
