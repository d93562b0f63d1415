/*
 * ob_command: the one-line commands orientbridge's reference sketches take from the host.
 *
 *   rate HZ\n    set the output rate to the nearest the sketch can do; it answers "# rate=R"
 *   rate\n       ask for the present rate; it answers "# rate=R"
 *
 * HZ is a positive decimal number (e.g. 50, 12.5). A line ends with \n or \r; bytes before the
 * word "rate" are ignored (a host may have sent a lone 'r', the MotionApps demos' start key);
 * a line longer than OB_COMMAND_MAX - 1 bytes is dropped whole. Any other line is
 * OB_COMMAND_UNKNOWN, which the sketches answer with "# error: ...". The replies start with
 * '#', so orientbridge's stream parsers skip them.
 *
 * Plain C99 with no Arduino types: the sketches and orientbridge's host tests (tests/firmware/)
 * compile this same file. Commands and replies: firmware_protocols/text/SPEC.md, "Set-up".
 */
#ifndef OB_COMMAND_H
#define OB_COMMAND_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define OB_COMMAND_MAX 32

enum {
    OB_COMMAND_NONE = 0,       /* no complete line yet */
    OB_COMMAND_RATE_QUERY = 1, /* "rate" */
    OB_COMMAND_RATE_SET = 2,   /* "rate HZ": the rate in *hz */
    OB_COMMAND_UNKNOWN = 3     /* any other line */
};

typedef struct {
    char line[OB_COMMAND_MAX];
    uint8_t length;
    uint8_t overflow;
} ob_command_reader;

/* An empty reader. */
void ob_command_init(ob_command_reader *reader);

/* Take one byte from the host. Returns OB_COMMAND_NONE until it ends a non-empty line, then
 * that line's command; for OB_COMMAND_RATE_SET the rate (Hz, > 0) is stored in *hz. */
int ob_command_feed(ob_command_reader *reader, uint8_t byte, float *hz);

#ifdef __cplusplus
}
#endif

#endif /* OB_COMMAND_H */
