/* The installed C API (nimbus_runtime.h) compiles as C99 and links: a refused load names the data. */
#include <nimbus_runtime.h>

#include <stdio.h>
#include <string.h>

int main(void) {
    const unsigned char bytes[8] = {0};
    nimbus_volume* v = nimbus_volume_load_memory(bytes, sizeof bytes, "consumer bytes");
    printf("runtime C consumer: %s\n", nimbus_last_error());
    return v == NULL && strstr(nimbus_last_error(), "consumer bytes") != NULL ? 0 : 1;
}
