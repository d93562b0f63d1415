"""MPU6050 DMP "teapot" frames of the I2Cdev MPU6050_DMP6 sketch. `parser` reads them (and
decodes a whole log at once); `driver` sends the key press the sketch waits for; `sim` is the
simulated sketch; `setup` sets the reference sketch's rate."""

from orientbridge.protocols.mpu6050_dmp.driver import Mpu6050DmpStarter
from orientbridge.protocols.mpu6050_dmp.parser import (
    FRAME_LEN,
    HEADER,
    NORM_TOLERANCE,
    Q14,
    TAIL,
    Mpu6050DmpParser,
)
from orientbridge.protocols.mpu6050_dmp.setup import Mpu6050DmpSetup
from orientbridge.protocols.mpu6050_dmp.sim import SimulatedMpu6050Dmp, encode_sample, frame

__all__ = [
    "FRAME_LEN",
    "HEADER",
    "NORM_TOLERANCE",
    "PROTOCOLS",
    "Q14",
    "TAIL",
    "Mpu6050DmpParser",
    "Mpu6050DmpSetup",
    "Mpu6050DmpStarter",
    "SimulatedMpu6050Dmp",
    "encode_sample",
    "frame",
]

Mpu6050DmpParser.driver_class = Mpu6050DmpStarter
# the simulated device imusim:// hosts, and its factory output as the plain-function hook
Mpu6050DmpParser.simulator = SimulatedMpu6050Dmp
Mpu6050DmpParser.setup_class = Mpu6050DmpSetup
Mpu6050DmpParser.encode_sample = staticmethod(encode_sample)

PROTOCOLS = [Mpu6050DmpParser]
