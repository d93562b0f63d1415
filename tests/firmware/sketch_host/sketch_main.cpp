// Runs a reference sketch's setup() and loop() on the host against the fake libraries (tests
// only). stdin: one scripted sensor entry per line, "KIND W X Y Z" (see ob_fake_sensor.h);
// the file named by $OB_SERIAL_INPUT (if set): what the host sends, lines "MS HEXBYTES".
// Serial output goes to stdout; each loop() call advances the simulated clock by 1 ms. The run
// ends 50 ms after the script is used up, or after 60 simulated seconds. stderr gets
// "reports_enabled N", "report_interval_us N" and "end_ms N".
#include <Arduino.h>
#include <Wire.h>

#include "ob_fake_sensor.h"

void setup();
void loop();

HostSerial Serial;
TwoWire Wire;
uint32_t ob_host::now_ms = 0;
uint8_t ob_host::input[4096];
uint32_t ob_host::input_ms[4096];
int ob_host::input_length = 0;
int ob_host::input_next = 0;
ob_fake::Entry ob_fake::script[4096];
int ob_fake::length = 0;
int ob_fake::next = 0;
int ob_fake::reports_enabled = 0;
uint32_t ob_fake::report_interval_us = 10000;
bool ob_fake::bus_stuck = false;

void ob_host::end_run()
{
    fflush(stdout);
    fprintf(stderr, "reports_enabled %d\n", ob_fake::reports_enabled);
    fprintf(stderr, "report_interval_us %lu\n", (unsigned long)ob_fake::report_interval_us);
    fprintf(stderr, "end_ms %lu\n", (unsigned long)ob_host::now_ms);
    exit(0);
}

static void read_serial_input()
{
    const char *path = getenv("OB_SERIAL_INPUT");
    FILE *f = path != NULL ? fopen(path, "r") : NULL;
    if (f == NULL) {
        return;
    }
    unsigned long ms;
    char hex[2048];
    while (fscanf(f, "%lu %2047s", &ms, hex) == 2) {
        for (const char *h = hex; h[0] != '\0' && h[1] != '\0'; h += 2) {
            unsigned int byte;
            if (ob_host::input_length < 4096 && sscanf(h, "%2x", &byte) == 1) {
                ob_host::input_ms[ob_host::input_length] = (uint32_t)ms;
                ob_host::input[ob_host::input_length++] = (uint8_t)byte;
            }
        }
    }
    fclose(f);
}

int main()
{
    read_serial_input();
    ob_fake::Entry e;
    while (ob_fake::length < 4096 &&
           scanf("%d %f %f %f %f", &e.kind, &e.w, &e.x, &e.y, &e.z) == 5) {
        if (e.kind == 3 && ob_fake::length == 0 && !ob_fake::bus_stuck) {
            ob_fake::bus_stuck = true;
        } else {
            ob_fake::script[ob_fake::length++] = e;
        }
    }
    setup();
    uint32_t done_at = 0;
    while ((done_at == 0 || ob_host::now_ms - done_at < 50) && ob_host::now_ms < ob_host::last_ms) {
        loop();
        ob_host::now_ms += 1;
        if (done_at == 0 && ob_fake::next >= ob_fake::length) {
            done_at = ob_host::now_ms;
        }
    }
    ob_host::end_run();
}
