// Host fake of Adafruit_BNO08x and its SH-2 types (tests only), with the library's names:
// getSensorEvent() hands out the scripted events (a rotation vector, another report, a reset),
// one per report interval of the simulated clock, as the hub does.
#pragma once
#include <Arduino.h>
#include <Wire.h>

#include "ob_fake_sensor.h"

typedef uint8_t sh2_SensorId_t;
enum { SH2_ACCELEROMETER = 0x01, SH2_ROTATION_VECTOR = 0x05, SH2_GAME_ROTATION_VECTOR = 0x08,
       SH2_ARVR_STABILIZED_RV = 0x28 };
typedef struct { float i, j, k, real; } sh2_RotationVector_t;
typedef struct { float i, j, k, real, accuracy; } sh2_RotationVectorWAcc_t;
typedef struct {
    uint8_t sensorId;
    uint8_t sequence;
    uint8_t status;
    uint64_t timestamp;
    uint32_t delay;
    union {
        sh2_RotationVectorWAcc_t rotationVector;
        sh2_RotationVector_t gameRotationVector;
        sh2_RotationVectorWAcc_t arvrStabilizedRV;
    } un;
} sh2_SensorValue_t;

class Adafruit_BNO08x {
public:
    explicit Adafruit_BNO08x(int8_t = -1) {}
    bool begin_I2C(uint8_t = 0x4A, TwoWire * = &Wire, int32_t = 0) { return Wire.transaction(); }
    bool enableReport(sh2_SensorId_t sensor, uint32_t interval_us = 10000)
    {
        reported_ = sensor;
        ob_fake::reports_enabled++;
        ob_fake::report_interval_us = interval_us;
        next_us_ = (uint64_t)ob_host::now_ms * 1000u + interval_us;
        return true;
    }
    bool wasReset()
    {
        if (ob_fake::next < ob_fake::length && ob_fake::script[ob_fake::next].kind == 2) {
            ob_fake::next++;
            return true;
        }
        return false;
    }
    bool getSensorEvent(sh2_SensorValue_t *value)
    {
        if (ob_fake::next >= ob_fake::length || ob_fake::script[ob_fake::next].kind == 2) {
            return false;
        }
        if ((uint64_t)ob_host::now_ms * 1000u < next_us_) {
            return false;  // the next report is not due yet
        }
        next_us_ += ob_fake::report_interval_us;
        const ob_fake::Entry &e = ob_fake::script[ob_fake::next++];
        *value = sh2_SensorValue_t();
        value->sensorId = e.kind == 0 ? reported_ : (uint8_t)SH2_ACCELEROMETER;
        value->status = 3;
        value->un.rotationVector.i = e.x;  // the chip's order: i, j, k, real
        value->un.rotationVector.j = e.y;
        value->un.rotationVector.k = e.z;
        value->un.rotationVector.real = e.w;
        value->un.rotationVector.accuracy = 0.05f;
        return true;
    }

private:
    sh2_SensorId_t reported_ = 0;
    uint64_t next_us_ = 0;
};
