/*
 * Host test harness for the reference firmware's framing code (tests/firmware/).
 *
 * Reads one command per stdin line and prints one line per command: the bytes the firmware
 * code produced, in hex, or "-" when it refused (returned 0). Floats travel as their 8-hex-digit
 * IEEE 754 bit patterns so NaN, -0.0 and every rounding case reach the C code exactly.
 *
 *   teapot COUNT W X Y Z          ob_teapot_frame from int16 Q14 components
 *   teapotf COUNT WB XB YB ZB     ob_teapot_q14_from_float on each component, then the frame
 *   dmp COUNT HEX32               ob_teapot_q14_from_dmp on a 16-byte FIFO packet, then the frame
 *   line SIZE T_MS WB XB YB ZB    ob_text_line into a SIZE-byte buffer
 *   line0 SIZE WB XB YB ZB        ob_text_line_no_time into a SIZE-byte buffer
 *   cmd HEX                       the bytes fed to a fresh ob_command reader; per command it
 *                                 returned: its kind (1 byte) and the rate (float32, big-endian)
 *
 * Every buffer is followed by guard bytes; "OVERFLOW" is printed if the code touched them.
 *
 * Built for the host, commands come from stdin. Built with avr-gcc (-DOB_AVR_COMMANDS=FILE),
 * the commands are compiled into flash from FILE (string literals, each command ending in \n)
 * and the results go out of the UART, so a simulator (simavr) runs the very same code with
 * 16-bit int and 32-bit double.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ob_command.h"
#include "ob_teapot.h"
#include "ob_text_line.h"

#define GUARD 16
#define GUARD_BYTE 0xA5

static unsigned char buffer[256 + GUARD];

static float float_from_bits(const char *hex)
{
    uint32_t bits = (uint32_t)strtoul(hex, NULL, 16);
    float v;
    memcpy(&v, &bits, sizeof v);
    return v;
}

static void emit(size_t len, size_t size, int text)
{
    size_t k;
    for (k = size; k < size + GUARD; ++k) {
        if (buffer[k] != GUARD_BYTE) {
            puts("OVERFLOW");
            return;
        }
    }
    if (len == 0) {
        /* A refused text line must still leave an empty string behind. */
        puts(text && size > 0 && buffer[0] != '\0' ? "NOT-EMPTY" : "-");
        return;
    }
    if (text && buffer[len] != '\0') {
        puts("NO-NUL");
        return;
    }
    for (k = 0; k < len; ++k) {
        printf("%02x", buffer[k]);
    }
    putchar('\n');
}

static void prepare(void)
{
    memset(buffer, GUARD_BYTE, sizeof buffer);
}

static void run_command(const char *cmd)
{
    char name[16];
    if (sscanf(cmd, "%15s", name) != 1) {
        return;
    }
    if (strcmp(name, "teapot") == 0) {
        unsigned int count;
        int w, x, y, z;
        int16_t q[4];
        sscanf(cmd, "%*s %u %d %d %d %d", &count, &w, &x, &y, &z);
        q[0] = (int16_t)w;
        q[1] = (int16_t)x;
        q[2] = (int16_t)y;
        q[3] = (int16_t)z;
        prepare();
        emit(ob_teapot_frame(buffer, OB_TEAPOT_FRAME_LEN, q, (uint8_t)count),
             OB_TEAPOT_FRAME_LEN, 0);
    } else if (strcmp(name, "teapotf") == 0) {
        unsigned int count;
        char b[4][16];
        int16_t q[4];
        int k;
        sscanf(cmd, "%*s %u %15s %15s %15s %15s", &count, b[0], b[1], b[2], b[3]);
        for (k = 0; k < 4; ++k) {
            q[k] = ob_teapot_q14_from_float(float_from_bits(b[k]));
        }
        prepare();
        emit(ob_teapot_frame(buffer, OB_TEAPOT_FRAME_LEN, q, (uint8_t)count),
             OB_TEAPOT_FRAME_LEN, 0);
    } else if (strcmp(name, "dmp") == 0) {
        unsigned int count;
        char hex[64];
        uint8_t packet[16];
        int16_t q[4];
        int k;
        sscanf(cmd, "%*s %u %63s", &count, hex);
        for (k = 0; k < 16; ++k) {
            unsigned int byte;
            sscanf(hex + 2 * k, "%2x", &byte);
            packet[k] = (uint8_t)byte;
        }
        ob_teapot_q14_from_dmp(packet, q);
        prepare();
        emit(ob_teapot_frame(buffer, OB_TEAPOT_FRAME_LEN, q, (uint8_t)count),
             OB_TEAPOT_FRAME_LEN, 0);
    } else if (strcmp(name, "line") == 0 || strcmp(name, "line0") == 0) {
        int timed = strcmp(name, "line") == 0;
        unsigned int size;
        unsigned long t_ms = 0;
        char b[4][16];
        float q[4];
        int k;
        if (timed) {
            sscanf(cmd, "%*s %u %lu %15s %15s %15s %15s", &size, &t_ms, b[0], b[1], b[2],
                   b[3]);
        } else {
            sscanf(cmd, "%*s %u %15s %15s %15s %15s", &size, b[0], b[1], b[2], b[3]);
        }
        if (size > 256) {
            size = 256;
        }
        for (k = 0; k < 4; ++k) {
            q[k] = float_from_bits(b[k]);
        }
        prepare();
        if (timed) {
            emit(ob_text_line((char *)buffer, size, (uint32_t)t_ms, q), size, 1);
        } else {
            emit(ob_text_line_no_time((char *)buffer, size, q), size, 1);
        }
    } else if (strcmp(name, "cmd") == 0) {
        char hex[400];
        ob_command_reader reader;
        size_t n = 0;
        size_t k;
        hex[0] = '\0';
        sscanf(cmd, "%*s %399s", hex);
        ob_command_init(&reader);
        prepare();
        for (k = 0; hex[k] != '\0' && hex[k + 1] != '\0'; k += 2) {
            unsigned int byte;
            float hz = 0.0f;
            int kind;
            uint32_t bits;
            int b;
            sscanf(hex + k, "%2x", &byte);
            kind = ob_command_feed(&reader, (uint8_t)byte, &hz);
            if (kind == OB_COMMAND_NONE || n + 5 > 256) {
                continue;
            }
            memcpy(&bits, &hz, sizeof bits);
            buffer[n++] = (unsigned char)kind;
            for (b = 0; b < 4; ++b) {
                buffer[n++] = (unsigned char)(bits >> (24 - 8 * b));
            }
        }
        emit(n, 256, 0);
    } else {
        printf("UNKNOWN %s\n", name);
    }
}

#ifdef OB_AVR_COMMANDS
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/pgmspace.h>
#include <avr/sleep.h>

static const char commands[] PROGMEM =
#include OB_AVR_COMMANDS
    ;

static int uart_put(char c, FILE *stream)
{
    (void)stream;
    while ((UCSR0A & (1 << UDRE0)) == 0) {
    }
    UDR0 = (uint8_t)c;
    return 0;
}

static FILE uart_out = FDEV_SETUP_STREAM(uart_put, NULL, _FDEV_SETUP_WRITE);

int main(void)
{
    char cmd[128];
    size_t at = 0;
    size_t len = 0;
    UBRR0 = 0; /* 1 Mbaud at 16 MHz */
    UCSR0B = (1 << TXEN0);
    stdout = &uart_out;
    while (at < sizeof commands - 1) {
        char c = (char)pgm_read_byte(&commands[at++]);
        if (c == '\n') {
            cmd[len] = '\0';
            run_command(cmd);
            len = 0;
        } else if (len + 1 < sizeof cmd) {
            cmd[len++] = c;
        }
    }
    puts("END");
    while ((UCSR0A & (1 << TXC0)) == 0) {
    }
    cli();
    sleep_mode(); /* simavr ends the run here */
    return 0;
}
#else
int main(void)
{
    char cmd[512];
    while (fgets(cmd, sizeof cmd, stdin) != NULL) {
        run_command(cmd);
    }
    return 0;
}
#endif
