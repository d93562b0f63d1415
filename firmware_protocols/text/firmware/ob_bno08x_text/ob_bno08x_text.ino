// orientbridge reference firmware: Hillcrest/CEVA BNO080/BNO085/BNO086 -> checksummed text lines.
//
// Prints the BNO08x's rotation vector as the line `orientbridge stream` reads as protocol `text`
// (firmware_protocols/text/SPEC.md):
//   $t,w,x,y,z*HH\r\n     t = millis() in seconds, w x y z with 6 decimals, NMEA XOR checksum
// at 100 Hz, 115200 baud. The BNO08x reports i, j, k, real (scalar LAST); the line is scalar
// first. Every other line starts with '#' (boot banner, errors, accuracy every 2 s):
// orientbridge ignores those. It takes one command from the host (ob_command.h): "rate HZ"
// asks the BNO08x for the nearest whole-microsecond report interval from 2500 us (400 Hz) to
// 1 s and answers "# rate=R" (the rate asked of the hub, which may run the next faster rate it
// has); "rate" alone answers with the present rate. The line and its checksum are written by ob_text_line.c, which
// orientbridge's tests compile on the host and check against the Python parser.
//
// Boards: Adafruit BNO085 (4754) or SparkFun BNO080/BNO086 breakouts, over I2C.
// Library: "Adafruit BNO08x" (works with both vendors' boards). Wiring and flashing: README.md.

#include <Wire.h>

#include <Adafruit_BNO08x.h>

#include "ob_command.h"
#include "ob_text_line.h"

// ---------------------------------------------------------------- settings
static const uint32_t OB_BAUD = 115200;         // orientbridge's default for `text`
static const uint8_t OB_BNO08X_ADDRESS = 0x4A;  // Adafruit boards: 0x4A; SparkFun boards: 0x4B
static const int8_t OB_RESET_PIN = -1;          // a pin wired to RST, or -1 for none
static const uint32_t OB_INTERVAL_US = 10000;   // report interval: 10 ms = 100 Hz (at reset)
static const uint32_t OB_STATUS_PERIOD_MS = 2000;
// Which fused orientation to send:
//   SH2_ROTATION_VECTOR        gyro + accel + magnetometer: heading from magnetic north (ENU)
//   SH2_GAME_ROTATION_VECTOR   gyro + accel only: no magnetic disturbances, heading drifts and
//                              starts wherever the board points at power-up
//   SH2_ARVR_STABILIZED_RV     rotation vector smoothed for head tracking
static const sh2_SensorId_t OB_REPORT = SH2_ROTATION_VECTOR;

// ---------------------------------------------------------------- state
static Adafruit_BNO08x bno08x(OB_RESET_PIN);
static sh2_SensorValue_t event;
static uint32_t nextStatus = 0;
static float accuracyRad = -1.0f;  // the rotation vector's heading accuracy estimate
static uint8_t status = 0;         // report status bits 1:0: 0 unreliable .. 3 high accuracy
static uint32_t intervalUs = OB_INTERVAL_US;  // changed by the host's "rate HZ"
static ob_command_reader commands;

static void enableReport()
{
    if (!bno08x.enableReport(OB_REPORT, intervalUs)) {
        Serial.println(F("# error: the BNO08x refused the rotation vector report"));
    }
}

static void printStatus()
{
    Serial.print(F("# status="));
    Serial.print(status);
    if (accuracyRad >= 0.0f) {
        Serial.print(F(" heading_accuracy_deg="));
        Serial.print(accuracyRad * 57.29578f, 1);
    }
    Serial.println();
}

// The chip's (i, j, k, real) as the line's scalar-first (w, x, y, z).
static void scalarFirst(float wxyz[4], float i, float j, float k, float real)
{
    wxyz[0] = real;
    wxyz[1] = i;
    wxyz[2] = j;
    wxyz[3] = k;
}

// The event's quaternion, scalar first; false for events that carry none.
static bool quaternionOf(const sh2_SensorValue_t &e, float wxyz[4])
{
    switch (e.sensorId) {
    case SH2_ROTATION_VECTOR: {
        const sh2_RotationVectorWAcc_t &r = e.un.rotationVector;
        scalarFirst(wxyz, r.i, r.j, r.k, r.real);
        accuracyRad = r.accuracy;
        return true;
    }
    case SH2_GAME_ROTATION_VECTOR: {
        const sh2_RotationVector_t &r = e.un.gameRotationVector;
        scalarFirst(wxyz, r.i, r.j, r.k, r.real);
        return true;
    }
    case SH2_ARVR_STABILIZED_RV: {
        const sh2_RotationVectorWAcc_t &r = e.un.arvrStabilizedRV;
        scalarFirst(wxyz, r.i, r.j, r.k, r.real);
        accuracyRad = r.accuracy;
        return true;
    }
    default:
        return false;
    }
}

// The host's "rate HZ" / "rate" lines, answered with "# rate=R" (R in Hz).
static void readCommands()
{
    while (Serial.available() > 0) {
        float hz = 0.0f;
        int command = ob_command_feed(&commands, (uint8_t)Serial.read(), &hz);
        if (command == OB_COMMAND_RATE_SET) {
            float interval = 1000000.0f / hz + 0.5f;  // whole microseconds, 2.5 ms to 1 s
            intervalUs = interval < 2500.0f      ? 2500
                         : interval > 1000000.0f ? 1000000
                                                 : (uint32_t)interval;
            enableReport();
        }
        if (command == OB_COMMAND_RATE_SET || command == OB_COMMAND_RATE_QUERY) {
            Serial.print(F("# rate="));
            Serial.println(1000000.0f / (float)intervalUs, 3);
        } else if (command == OB_COMMAND_UNKNOWN) {
            Serial.println(F("# error: send rate HZ (e.g. rate 50) or rate"));
        }
    }
}

void setup()
{
    Serial.begin(OB_BAUD);
    Serial.println(F("# orientbridge text firmware: BNO08x rotation vector, lines $t,w,x,y,z*HH"));
    Wire.begin();
#if defined(WIRE_HAS_TIMEOUT)
    // The AVR core's Wire has no timeout by default: with SDA or SCL held low (an unpowered
    // breakout, a short) the first transaction would hang forever, silently. 25 ms (the SMBus
    // limit, room for the sensor's clock stretching), then reset the TWI and report failure.
    Wire.setWireTimeout(25000, true);
#endif
    while (!bno08x.begin_I2C(OB_BNO08X_ADDRESS)) {
        Serial.println(F("# error: no BNO08x answers on I2C: check SDA/SCL/VIN/GND and "
                         "OB_BNO08X_ADDRESS (0x4A Adafruit, 0x4B SparkFun)"));
        delay(2000);
    }
    ob_command_init(&commands);
    enableReport();
    nextStatus = millis() + OB_STATUS_PERIOD_MS;
}

void loop()
{
    readCommands();
    // The sensor forgets its reports when it resets (brown-out, watchdog): ask again.
    if (bno08x.wasReset()) {
        Serial.println(F("# BNO08x was reset: enabling the report again"));
        enableReport();
    }
    if (bno08x.getSensorEvent(&event)) {
        float wxyz[4];
        if (quaternionOf(event, wxyz)) {
            status = event.status & 0x03;
            char line[OB_TEXT_LINE_MAX];
            size_t length = ob_text_line(line, sizeof line, millis(), wxyz);
            if (length > 0) {
                Serial.write((const uint8_t *)line, length);
            }
        }
    }
    uint32_t now = millis();
    if ((int32_t)(now - nextStatus) >= 0) {
        nextStatus = now + OB_STATUS_PERIOD_MS;
        printStatus();
    }
}
