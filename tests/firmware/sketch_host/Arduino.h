// Host stand-in for the parts of the Arduino core the reference sketches use (tests only).
// Serial writes to stdout; millis() is a simulated clock that sketch_main.cpp advances.
#pragma once

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

typedef bool boolean;
typedef uint8_t byte;

class __FlashStringHelper;
#define F(text) (reinterpret_cast<const __FlashStringHelper *>(text))

namespace ob_host {
extern uint32_t now_ms;
// Bytes the host sends the sketch: input[k] arrives at millisecond input_ms[k] (sketch_main.cpp
// reads them from the file named by $OB_SERIAL_INPUT, lines "MS HEXBYTES").
extern uint8_t input[4096];
extern uint32_t input_ms[4096];
extern int input_length;
extern int input_next;
const uint32_t last_ms = 60000;  // a sketch still waiting after 60 simulated s is stopped
void end_run();                  // flush, report to stderr, exit 0
}

inline uint32_t millis() { return ob_host::now_ms; }
inline void delay(uint32_t ms)
{
    ob_host::now_ms += ms;
    if (ob_host::now_ms >= ob_host::last_ms) {
        ob_host::end_run();  // e.g. setup() retrying a sensor that never answers
    }
}

class HostSerial {
public:
    void begin(uint32_t) {}
    int available()
    {
        int n = 0;
        for (int k = ob_host::input_next; k < ob_host::input_length; ++k) {
            if (ob_host::input_ms[k] > ob_host::now_ms) {
                break;
            }
            ++n;
        }
        return n;
    }
    int read() { return available() > 0 ? ob_host::input[ob_host::input_next++] : -1; }
    size_t write(uint8_t b) { return fwrite(&b, 1, 1, stdout); }
    size_t write(const uint8_t *data, size_t n) { return fwrite(data, 1, n, stdout); }
    size_t print(const __FlashStringHelper *s) { return print(reinterpret_cast<const char *>(s)); }
    size_t print(const char *s) { return (size_t)printf("%s", s); }
    size_t print(char c) { return write((uint8_t)c); }
    size_t print(unsigned char v, int = 10) { return (size_t)printf("%u", (unsigned)v); }
    size_t print(int v, int = 10) { return (size_t)printf("%d", v); }
    size_t print(unsigned int v, int = 10) { return (size_t)printf("%u", v); }
    size_t print(long v, int = 10) { return (size_t)printf("%ld", v); }
    size_t print(unsigned long v, int = 10) { return (size_t)printf("%lu", v); }
    size_t print(double v, int digits = 2) { return (size_t)printf("%.*f", digits, v); }
    size_t println() { return print("\r\n"); }
    template <typename T> size_t println(T v) { return print(v) + println(); }
    template <typename T> size_t println(T v, int d) { return print(v, d) + println(); }
};

extern HostSerial Serial;
