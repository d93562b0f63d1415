// orientbridge reference firmware: Bosch BNO055 (fusion mode NDOF) -> checksummed text lines.
//
// Prints the BNO055's quaternion as the line `orientbridge stream` reads as protocol `text`
// (firmware_protocols/text/SPEC.md):
//   $t,w,x,y,z*HH\r\n     t = millis() in seconds, w x y z with 6 decimals, NMEA XOR checksum
// at 100 Hz (the BNO055's fusion rate), 115200 baud. Every other line starts with '#' (boot
// banner, errors, calibration status every 2 s): orientbridge ignores those.
// It takes one command from the host (ob_command.h): "rate HZ" sets the line rate to the
// nearest whole-millisecond period from 10 ms (100 Hz) to 1 s and answers "# rate=R"; "rate"
// alone answers with the present rate (`orientbridge setup --protocol text --rate HZ`).
// The line and its checksum are written by ob_text_line.c, which orientbridge's tests compile
// on the host and check against the Python parser.
//
// Board: any BNO055 breakout over I2C (Adafruit 2472, the GY-BNO055 clones...).
// Libraries: "Adafruit BNO055" and "Adafruit Unified Sensor". Wiring and flashing: README.md.

#include <Wire.h>

#include <Adafruit_BNO055.h>
#include <Adafruit_Sensor.h>

#include "ob_command.h"
#include "ob_text_line.h"

// ---------------------------------------------------------------- settings
static const uint32_t OB_BAUD = 115200;        // orientbridge's default for `text`
static const uint8_t OB_BNO055_ADDRESS = 0x28; // 0x29 when the board's ADR pin is high
static const bool OB_EXTERNAL_CRYSTAL = true;  // false if your board has no 32.768 kHz crystal
static const uint32_t OB_PERIOD_MS = 10;       // one line per 10 ms = 100 Hz (at reset)
static const uint32_t OB_STATUS_PERIOD_MS = 2000;

// ---------------------------------------------------------------- state
static Adafruit_BNO055 bno(-1, OB_BNO055_ADDRESS, &Wire);
static uint32_t nextSample = 0;
static uint32_t nextStatus = 0;
static uint32_t periodMs = OB_PERIOD_MS;  // changed by the host's "rate HZ"
static ob_command_reader commands;

static void printCalibration()
{
    // 0 = uncalibrated .. 3 = fully calibrated; move the board in a figure eight for the
    // magnetometer, hold it still for the gyro, and tilt it through several poses for the accel.
    uint8_t system = 0, gyro = 0, accel = 0, mag = 0;
    bno.getCalibration(&system, &gyro, &accel, &mag);
    Serial.print(F("# calibration system="));
    Serial.print(system);
    Serial.print(F(" gyro="));
    Serial.print(gyro);
    Serial.print(F(" accel="));
    Serial.print(accel);
    Serial.print(F(" mag="));
    Serial.println(mag);
}

// The host's "rate HZ" / "rate" lines, answered with "# rate=R" (R in Hz).
static void readCommands()
{
    while (Serial.available() > 0) {
        float hz = 0.0f;
        int command = ob_command_feed(&commands, (uint8_t)Serial.read(), &hz);
        if (command == OB_COMMAND_RATE_SET) {
            float period = 1000.0f / hz + 0.5f;  // whole milliseconds, 10 ms to 1 s
            periodMs = period < 10.0f ? 10 : period > 1000.0f ? 1000 : (uint32_t)period;
            nextSample = millis() + periodMs;  // the first line at the new rate one period on
        }
        if (command == OB_COMMAND_RATE_SET || command == OB_COMMAND_RATE_QUERY) {
            Serial.print(F("# rate="));
            Serial.println(1000.0f / (float)periodMs, 3);
        } else if (command == OB_COMMAND_UNKNOWN) {
            Serial.println(F("# error: send rate HZ (e.g. rate 50) or rate"));
        }
    }
}

void setup()
{
    Serial.begin(OB_BAUD);
    Serial.println(F("# orientbridge text firmware: BNO055 NDOF, lines $t,w,x,y,z*HH (t in s)"));
    Wire.begin();
#if defined(WIRE_HAS_TIMEOUT)
    // The AVR core's Wire has no timeout by default: with SDA or SCL held low (an unpowered
    // breakout, a short) the first transaction would hang forever, silently. 25 ms (the SMBus
    // limit, room for the sensor's clock stretching), then reset the TWI and report failure.
    Wire.setWireTimeout(25000, true);
#endif
    // begin() resets the chip, waits for it in CONFIG mode, then switches to its default mode,
    // NDOF (9-axis fusion). (Not named here: older library versions scope the mode enum inside
    // the class, newer ones do not.)
    while (!bno.begin()) {
        Serial.println(F("# error: no BNO055 answers on I2C: check SDA/SCL/VIN/GND and "
                         "OB_BNO055_ADDRESS (0x28, or 0x29 with ADR high)"));
        delay(2000);
    }
    bno.setExtCrystalUse(OB_EXTERNAL_CRYSTAL);
    ob_command_init(&commands);
    nextSample = millis();
    nextStatus = nextSample + OB_STATUS_PERIOD_MS;
}

void loop()
{
    readCommands();
    uint32_t now = millis();
    if ((int32_t)(now - nextSample) < 0) {
        return;
    }
    // Keep a steady rate; after a stall (e.g. a busy serial port) skip ahead, do not burst.
    nextSample += periodMs;
    if ((int32_t)(now - nextSample) >= 0) {
        nextSample = now + periodMs;
    }

    // All zeros until the fusion has started: the host counts such lines as bad quaternions.
    imu::Quaternion q = bno.getQuat();
    const float wxyz[4] = {(float)q.w(), (float)q.x(), (float)q.y(), (float)q.z()};
    char line[OB_TEXT_LINE_MAX];
    size_t length = ob_text_line(line, sizeof line, now, wxyz);
    if (length > 0) {
        Serial.write((const uint8_t *)line, length);
    }

    if ((int32_t)(now - nextStatus) >= 0) {
        nextStatus = now + OB_STATUS_PERIOD_MS;
        printCalibration();
    }
}
