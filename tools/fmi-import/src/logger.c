/* The master's fmi2CallbackLogger: formats the FMU's printf-style message and hands the text to
   the Rust sink. Rust cannot define a variadic function on stable, so this shim does. */
#include <stdarg.h>
#include <stdio.h>

void prnn_master_log_sink(void *env, const char *instance, int status, const char *category,
                          const char *message);

void prnn_master_logger(void *env, const char *instance, int status, const char *category,
                        const char *message, ...) {
    char text[8192];
    va_list args;
    va_start(args, message);
    if (message == NULL) {
        text[0] = '\0';
    } else {
        vsnprintf(text, sizeof text, message, args);
    }
    va_end(args);
    prnn_master_log_sink(env, instance, status, category, text);
}
