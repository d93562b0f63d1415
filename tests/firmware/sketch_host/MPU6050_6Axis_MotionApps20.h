// Host fake of the I2Cdev MPU6050 DMP class (tests only), with the library's method names.
// Each FIFO packet carries the next scripted quaternion as four Q30 big-endian words; packets
// come at the DMP's FIFO rate, 200 Hz / (1 + X), X the byte written to bank 2, address 0x17
// (D_0_22's second byte; MotionApps 2.0 loads 1: 100 Hz) on the simulated clock.
#pragma once
#include "I2Cdev.h"
#include "ob_fake_sensor.h"

class MPU6050 {
public:
    explicit MPU6050(uint8_t = 0x68, void * = 0) {}
    void initialize() { Wire.transaction(); }
    bool testConnection() { return Wire.transaction(); }
    uint8_t dmpInitialize() { return 0; }
    void CalibrateAccel(uint8_t = 15) { Serial.print(F("......")); }
    void CalibrateGyro(uint8_t = 15) { Serial.print(F("......")); }
    void setDMPEnabled(bool) { next_us_ = (uint64_t)ob_host::now_ms * 1000u + period_us(); }
    bool writeMemoryBlock(const uint8_t *data, uint16_t size, uint8_t bank = 0,
                          uint8_t address = 0, bool = true, bool = false)
    {
        for (uint16_t k = 0; k < size; ++k) {
            if (bank == 0x02 && address + k == 0x17) {
                divisor_ = data[k];
            }
        }
        return true;
    }
    void resetFIFO() { next_us_ = (uint64_t)ob_host::now_ms * 1000u + period_us(); }
    uint8_t dmpGetCurrentFIFOPacket(uint8_t *packet)
    {
        if (ob_fake::next >= ob_fake::length) {
            return 0;
        }
        if ((uint64_t)ob_host::now_ms * 1000u < next_us_) {
            return 0;  // the DMP has not produced the next packet yet
        }
        next_us_ += period_us();
        const ob_fake::Entry &e = ob_fake::script[ob_fake::next++];
        const float q[4] = {e.w, e.x, e.y, e.z};
        for (int k = 0; k < 4; ++k) {
            double scaled = (double)q[k] * 1073741824.0;  // Q30
            int32_t v = scaled >= 2147483647.0 ? 2147483647 : (int32_t)scaled;
            uint32_t bits = (uint32_t)v;
            for (int b = 0; b < 4; ++b) {
                packet[4 * k + b] = (uint8_t)(bits >> (24 - 8 * b));
            }
        }
        return 1;
    }

private:
    uint32_t period_us() const { return 5000u * (1u + divisor_); }
    uint8_t divisor_ = 1;
    uint64_t next_us_ = 0;
};
