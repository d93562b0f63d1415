/* ob_command: the reference sketches' one-line commands (see ob_command.h). */
#include "ob_command.h"

void ob_command_init(ob_command_reader *reader)
{
    reader->length = 0;
    reader->overflow = 0;
}

/* The positive decimal number in text (digits, at most one '.', at most 6 digits before it),
 * or a negative value when text is not one. */
static float parse_rate(const char *text)
{
    uint32_t whole = 0;
    uint32_t fraction = 0;
    uint32_t scale = 1;
    uint8_t digits = 0;
    uint8_t in_fraction = 0;
    for (; *text != '\0'; ++text) {
        char c = *text;
        if (c == '.' && !in_fraction) {
            in_fraction = 1;
        } else if (c >= '0' && c <= '9') {
            uint32_t d = (uint32_t)(c - '0');
            if (!in_fraction) {
                if (++digits > 6) {
                    return -1.0f;
                }
                whole = whole * 10u + d;
            } else if (scale < 1000000u) {
                fraction = fraction * 10u + d;
                scale *= 10u;
            }
        } else {
            return -1.0f;
        }
    }
    if (digits == 0 && scale == 1) {
        return -1.0f; /* no digit at all ("." or nothing) */
    }
    return (float)whole + (float)fraction / (float)scale;
}

static int parse_line(const char *line, float *hz)
{
    const char *word = NULL;
    const char *p;
    float value;
    for (p = line; p[0] != '\0'; ++p) {
        if (p[0] == 'r' && p[1] == 'a' && p[2] == 't' && p[3] == 'e') {
            word = p + 4;
            break;
        }
    }
    if (word == NULL) {
        return OB_COMMAND_UNKNOWN;
    }
    while (*word == ' ' || *word == '\t') {
        ++word;
    }
    if (*word == '\0') {
        return OB_COMMAND_RATE_QUERY;
    }
    value = parse_rate(word);
    if (!(value > 0.0f)) {
        return OB_COMMAND_UNKNOWN;
    }
    *hz = value;
    return OB_COMMAND_RATE_SET;
}

int ob_command_feed(ob_command_reader *reader, uint8_t byte, float *hz)
{
    int command = OB_COMMAND_NONE;
    if (byte == '\n' || byte == '\r') {
        if (reader->length > 0 && !reader->overflow) {
            size_t end = reader->length;
            while (end > 0 && (reader->line[end - 1] == ' ' || reader->line[end - 1] == '\t')) {
                --end;
            }
            reader->line[end] = '\0';
            command = parse_line(reader->line, hz);
        }
        ob_command_init(reader);
    } else if (reader->length + 1u < OB_COMMAND_MAX) {
        reader->line[reader->length++] = (char)byte;
    } else {
        reader->overflow = 1;
    }
    return command;
}
