// orientbridge reference firmware: MPU6050 + DMP -> "teapot" frames.
//
// Streams the DMP's fused quaternion as the 14-byte frame `orientbridge stream` reads as
// protocol `mpu6050-dmp` (firmware_protocols/mpu6050-dmp/SPEC.md):
//   '$' 0x02 | w x y z int16 big-endian Q14 | 0x00 | count | '\r' '\n'   at ~100 Hz, 115200 baud.
// Unlike the library's demo it starts at once (no key press needed) and its boot text lines
// start with '#'. The framing lives in ob_teapot.c, which orientbridge's tests compile on the
// host and check against the Python parser.
// It takes one command from the host (ob_command.h): "rate HZ" sets the DMP's FIFO rate to the
// nearest 200 Hz / (1 + X), X = 0..255 (the MotionApps 2.0 divisor in DMP memory bank 2,
// address 0x16), and answers "# rate=R" between the frames; "rate" alone answers with the
// present rate (`orientbridge setup --protocol mpu6050-dmp --rate HZ`).
//
// Libraries: "MPU6050" by Electronic Cats (Library Manager; it carries I2Cdev and the DMP
// code), or I2Cdev + MPU6050 from github.com/jrowberg/i2cdevlib. Wiring and flashing: README.md.

#include <Wire.h>

#include "I2Cdev.h"
#include "MPU6050_6Axis_MotionApps20.h"
#include "ob_command.h"
#include "ob_teapot.h"

// ---------------------------------------------------------------- settings
static const uint32_t OB_BAUD = 115200;       // orientbridge's default for mpu6050-dmp
static const uint8_t OB_MPU_ADDRESS = 0x68;   // 0x69 when the board's AD0 pin is high
static const bool OB_CALIBRATE_AT_BOOT = true; // measure gyro/accel offsets at reset:
                                               // keep the board still and level for ~1 s
static const uint32_t OB_I2C_HZ = 400000;     // fast-mode I2C; use 100000 on long wires

// ---------------------------------------------------------------- state
static MPU6050 mpu(OB_MPU_ADDRESS);
static uint8_t fifoPacket[64];   // one DMP FIFO packet (42 bytes with MotionApps 2.0)
static uint8_t frameCount = 0;   // the frame's packet counter: the host's `seq`, wraps at 256
static const __FlashStringHelper *failure = NULL;  // set when the sensor could not start
static uint8_t failureCode = 0;
static uint32_t lastFailureReport = 0;
// The DMP's FIFO rate divisor X (rate 200 Hz / (1 + X)); MotionApps 2.0 loads 1 (100 Hz).
static uint8_t fifoDivisor = 1;
static ob_command_reader commands;

static void reportFailure()
{
    // A text line every 2 s: visible in a serial monitor, skipped by orientbridge.
    if (lastFailureReport != 0 && millis() - lastFailureReport < 2000UL) {
        return;
    }
    lastFailureReport = millis();
    Serial.print(F("# error: "));
    Serial.print(failure);
    if (failureCode != 0) {
        Serial.print(F(" (code "));
        Serial.print(failureCode);
        Serial.print(')');
    }
    Serial.println();
}

// The host's "rate HZ" / "rate" lines, answered with "# rate=R" (R in Hz).
static void readCommands()
{
    while (Serial.available() > 0) {
        float hz = 0.0f;
        int command = ob_command_feed(&commands, (uint8_t)Serial.read(), &hz);
        if (command == OB_COMMAND_RATE_SET && failure == NULL) {
            float divisor = 200.0f / hz + 0.5f - 1.0f;  // the nearest 200 / (1 + X)
            fifoDivisor = divisor < 0.0f ? 0 : divisor > 255.0f ? 255 : (uint8_t)divisor;
            // D_0_22 (inv_set_fifo_rate): bank 2, address 0x16, two bytes 00 X
            const uint8_t rate[2] = {0x00, fifoDivisor};
            mpu.writeMemoryBlock(rate, 2, 0x02, 0x16);
            mpu.resetFIFO();  // the packets queued at the old rate go
        }
        if (command == OB_COMMAND_RATE_SET || command == OB_COMMAND_RATE_QUERY) {
            Serial.print(F("\r\n# rate="));  // the line starts after any frame bytes
            Serial.println(200.0f / (float)(1 + fifoDivisor), 3);
        } else if (command == OB_COMMAND_UNKNOWN) {
            Serial.println(F("\r\n# error: send rate HZ (e.g. rate 50) or rate"));
        }
    }
}

void setup()
{
    Serial.begin(OB_BAUD);
    Wire.begin();
    Wire.setClock(OB_I2C_HZ);
#if defined(WIRE_HAS_TIMEOUT)
    // The AVR core's Wire has no timeout by default: with SDA or SCL held low (an unpowered
    // breakout, a short) the first transaction would hang forever, silently. 25 ms (the SMBus
    // limit, room for the sensor's clock stretching), then reset the TWI and report failure.
    Wire.setWireTimeout(25000, true);
#endif
    Serial.println(F("# orientbridge mpu6050-dmp firmware: binary teapot frames follow"));
    ob_command_init(&commands);

    mpu.initialize();
    if (!mpu.testConnection()) {
        failure = F("no MPU6050 answers on I2C: check SDA/SCL/VCC/GND and OB_MPU_ADDRESS");
        return;
    }
    failureCode = mpu.dmpInitialize();  // 0 = ok, 1 = memory load failed, 2 = config failed
    if (failureCode != 0) {
        failure = F("DMP initialisation failed");
        return;
    }
    if (OB_CALIBRATE_AT_BOOT) {
        mpu.CalibrateAccel(6);  // the library prints progress dots: the host skips them
        mpu.CalibrateGyro(6);
        Serial.println();
    }
    mpu.setDMPEnabled(true);
}

void loop()
{
    readCommands();
    if (failure != NULL) {
        reportFailure();
        return;
    }
    // Polls the FIFO (no interrupt pin needed); resets it by itself after an overflow.
    if (!mpu.dmpGetCurrentFIFOPacket(fifoPacket)) {
        return;
    }
    int16_t q14[4];
    uint8_t frame[OB_TEAPOT_FRAME_LEN];
    ob_teapot_q14_from_dmp(fifoPacket, q14);
    if (ob_teapot_frame(frame, sizeof frame, q14, frameCount) == OB_TEAPOT_FRAME_LEN) {
        Serial.write(frame, sizeof frame);
        frameCount++;  // uint8_t: wraps 255 -> 0 like the host expects
    }
}
