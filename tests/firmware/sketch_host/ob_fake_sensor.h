// The scripted sensor behind the fake libraries (tests only): sketch_main.cpp fills `script`
// from stdin; each fake hands out the next entry when the sketch asks for data.
#pragma once
#include <stdint.h>

namespace ob_fake {
struct Entry {
    int kind;        // 0: quaternion, 1: a report without one (BNO08x), 2: sensor reset (BNO08x),
                     // 3 (first entry only): SDA held low, no I2C transaction completes
    float w, x, y, z;
};
extern Entry script[4096];
extern int length;   // entries in script
extern int next;     // next entry to hand out
extern int reports_enabled;  // BNO08x enableReport() calls
extern uint32_t report_interval_us;  // BNO08x: the interval of the last enableReport()
extern bool bus_stuck;       // script kind 3: the I2C bus is held low
}
