"""Physical parameters of the simulated vehicles, in one place, with where each value comes from.

A simulated vehicle is an ordinary :class:`~propwatch.vehicle.Vehicle` (geometry and rotor
numbering) whose ``params`` dict holds every number below. :data:`SIM_VEHICLES` has the four
built-in ones; a custom vehicle (TOML with a ``[params]`` table) can be simulated when it gives
the same keys (see :class:`SimParams`; missing keys raise an error naming them, except the few
with a default: the log rate and logger, and the tip-loss length, which default to the F450's).

Sources and reasoning for the F450 (the paper's vehicle, section "Data acquisition"):

- mass 1.5 kg, 10x4.5 propellers, 920 KV motors, 4S battery (14.8 V): the paper.
- arm 0.225 m: the 450 mm motor-to-motor diagonal of the DJI F450 frame.
- inertia: summed from parts (four 65 g motors with propellers at the arm tips, 40 g arms,
  25 g ESCs at mid-arm, 0.8 kg of plates, battery and electronics as a 15x15x6 cm box):
  Ixx = Iyy ~ 0.011, Izz ~ 0.021 kg m^2.
- thrust coefficient k_T = 1.352e-5 N/(rad/s)^2: the paper's hover point (0.375 kg per rotor,
  3.68 N, at its measured healthy peak of 83 Hz, 521 rad/s), which also matches APC 10x4.7
  static data (about
  1 kg at 8000 rpm).
- drag torque coefficient k_Q = 0.016 m * k_T: APC 10x4.7 static data (about 141 W at
  8000 rpm and 9.3 N: Q/T = 0.018 m), rounded down for the thinner 1045 blade.
- full-throttle loaded speed: 0.8 * KV * V (a loaded 920 KV motor on 4S turns about 80 % of
  its no-load speed) = 1141 rad/s; idle speed 0.2 of that. With a linear speed-per-throttle
  ESC this puts the hover thrust command at about 0.33, as the real ULog logs (0.32 mean
  ``actuator_controls_0`` thrust in flight).
- motor time constant 50 ms: a 22xx motor with a 10-inch propeller (about 15 ms mechanical)
  behind an ESC's throttle filtering; 50 ms also gives the real log's narrow 1/rev peak
  (about 3 Hz wide over a few seconds of hover) under the turbulence below.
- rotor hub height 0.04 m above the centre of mass (motor plus propeller adapter).
- propeller radius 0.127 m (10 in), hub radius 0.012 m, blade linear mass density inboard of
  the tip's rounded end 0.0266 kg/m (chord about 12 mm, mean thickness about 2 mm, nylon/ABS
  1.15 g/cm^3): the value at which the real 0/15 mm propeller's imbalance, 2.7e-5 kg m, gives
  the real log's 1/rev peak through the frame transfer below; blade mass centre of the thrust
  at 0.7 R.
- residual imbalance 2e-6 kg m (2 g mm) per rotor: a hobby-balanced propeller and motor bell
  (about ISO 1940 grade G16 at hover speed for a 12 g propeller plus bell).
- controller gains: the real ULog's parameters (MC_ROLLRATE_P 0.15, _I 0.05, _D 0.003,
  MC_ROLL_P 7, MC_YAWRATE_P 0.3, _I 0.1, MC_YAW_P 2.8, MC_*_INT_LIM 0.3, rate limits
  220/220/200 deg/s, IMU_GYRO_CUTOFF 40 Hz, IMU_DGYRO_CUTOFF 30 Hz).
- IMU noise: MPU6000 datasheet densities (accelerometer 400 ug/sqrt(Hz), gyroscope
  0.005 deg/s/sqrt(Hz)), the Pixhawk 2.4.8's main IMU.
- frame transfer (``frame_*``): the IMU does not see the rigid-body response of a 1/rev force
  but the frame's, which is much larger (the F450's arms and the controller's mount flex).
  Modelled as one damped mode (natural frequency, damping ratio) with a gain per output axis,
  calibrated so that ``asymmetric:0:15@1`` reproduces the real ULog's 1/rev peak (acc-x Welch
  peak, fs 222 Hz, 256 samples: real 45 (m/s^2)^2/Hz at 86.7 Hz, simulated 120 s flight 34 at
  85.0 Hz; mean PSD over 80-95 Hz of the 222 Hz signal matrix, the real log less its first and
  last 5 s, a simulated 30 s flight: gyro x/y real 0.023/0.035, simulated 0.029 (rad/s)^2/Hz,
  gyro z two orders lower in both; torque roll/pitch real 0.0011/0.0016, simulated 0.0013).
  ``frame_acc_z_coupling``: part of an in-plane hub force that reaches the IMU
  vertically through arm torsion (the real log's acc-z peak is as high as acc-x).
  ``frame_gyro_z_phase_deg``: the yaw rate's 1/rev response leads the rigid body's by 90
  degrees. The phases between the axes come from the real log's 1/rev correlations (see
  :mod:`propwatch.sim.sensors`). With the arm-torsion term no longer acting as a moment,
  gyro x/y come from the rigid-body moment of the in-plane force alone, hence the gain of 18
  (the PSDs above).
- broadband airframe vibration (prop wash, motor ripple): white noise low-passed at 60 Hz plus
  the frame's response to it (a band around a 70 Hz mode), sized to the real log's spectrum
  away from the rotor peaks (acc x/y about 0.02 at 10-30 Hz rising to 0.05-0.06 at 30-60 Hz,
  acc z about 0.3-0.7 (m/s^2)^2/Hz; gyro x/y 1e-5 to 1e-4 (rad/s)^2/Hz at 10-60 Hz).
- the build of an airframe (drawn once per airframe seed, the same in every flight of it, as
  the paper flew all 18 propellers on one F450): centre of mass 2 mm rms off the rotors'
  centre, motors tilted by arm twist (a constant yaw torque of 0.015 N m rms, about 0.02 of
  yaw command; the real log trims yaw by +0.02 to +0.04, part of it the damaged rotor's lost
  drag torque), k_T spread 1 % and k_Q 2 % between rotors (motor and propeller tolerances).
  Per flight: the battery strapped on by hand a little differently (centre of mass 2 mm rms
  more: a 0.5 kg pack placed within about +-1 cm on a 1.5 kg vehicle) and indoor air
  turbulence 0.06 N m rms on roll and pitch (tau 0.2 s): a healthy flight has small trims and
  low-frequency torque activity, as a real one. The placement's spread is calibrated on the
  paper's per-propeller table (``benchmarks/check_models.py --only paper``): trims that differ
  from flight to flight as much as the smallest cuts move them keep those cuts in what healthy
  flights show (the 0/5 mm propeller then taken for a longitudinal slit, the 5/5 mm one for
  healthy, as in the paper's real flights).

The hexa (1.9 kg, 10x4.5) is scaled from the same reasoning; its values are estimates, not fits
to logs. The carbon quad (2.1 kg empty, 14x5.5 propellers) starts from the same reasoning and is
calibrated on its two real logs (healthy and asymmetric rotor-1 damage, both with a 1 kg payload)
by ``benchmarks/check_carbon.py``, which says what each number is fitted to: ``kt`` (the healthy
hover 1/rev line at the all-up mass), the frame transfer (``frame_*``: the damaged flight's 1/rev
level per axis, and the 2/rev band against the 1/rev band), ``residual_imbalance_kg_m`` (the
healthy flight's 1/rev level, hence the cut's growth) and the broadband levels (the floor between
the lines). ``blade_tip_density_kg_m`` is an estimate for a thin carbon blade tip (chord about
15 mm, 0.7 mm thick, 1.5 g/cm^3), not a fit: with the frame gains it only sets their product.

Sources and reasoning for the Crazyflie 2.1 (``crazyflie``: the ``crazyflie`` preset's geometry
and firmware numbering, M1 front-right ccw, M2 rear-right cw, M3 rear-left ccw, M4 front-left cw,
92 mm motor-to-motor diagonal; 7x16 mm coreless brushed motors, 47 mm propellers, 1S LiPo), set
against CrazyPAD's healthy E8 flights by ``benchmarks/check_crazyflie.py``:

- thrust and drag torque coefficients: Förster's system identification of the Crazyflie 2.0
  (ETH Zurich, 2015; the values are quoted by Luis and Le Ny, arXiv:1608.05786):
  C_T = 3.1582e-10 N/rpm^2 and C_D = 7.9379e-12 N m/rpm^2, that is k_T = 2.88e-8 N/(rad/s)^2
  and k_Q = 7.24e-10 N m/(rad/s)^2 (k_Q/k_T = 0.025 m). Bitcraze's own thrust-stand table
  (firmware documentation, "PWM to thrust") gives about 2.1e-8 N/(rad/s)^2 (24.4 g at 15924 rpm
  for the whole vehicle); Förster's k_T goes with his speed map below, so the pair is used.
- rotor speed per motor command: Förster's linear map rpm = 0.2685 PWM + 4070.3 (PWM 0-65535),
  which is the simulator's linear speed-per-throttle law with a full-duty speed of 21666 rpm
  (2269 rad/s) and an intercept of 4070 rpm (``idle_speed_ratio`` 0.188; in flight the map is
  only used above it). The motor's KV is not published: ``battery_v`` is the 1S LiPo's nominal
  3.7 V, ``loaded_speed_ratio`` 1, and ``kv_rpm_per_v`` the full-duty speed per volt (5856).
  The firmware's battery-voltage compensation of the motor command is not modelled.
- mass 28.8 g: the Crazyflie 2.1's 27 g with its battery plus the uSD deck that wrote the
  logs; the value within that range is the one at which the maps above put the hover thrust
  command at the real flights' 0.62 (``cmd_thrust`` / 65535 in the air). The hover rotor speed
  is then 1566 rad/s, 249 Hz: far above the 50 Hz Nyquist frequency of the 100 Hz log, so the
  1/rev line folds (to 49 Hz at 100 Hz, 47 Hz at the real logs' 101.2 Hz; it moves by 2.5 Hz per
  1 % of rotor speed).
  The healthy E8 logs show no line (the firmware low-passes the IMU before logging, below); in
  CrazyPAD's flights with one tip of M3 cut 3 mm, lines at 36-48 Hz in gyro x/y and 40-45 Hz in
  acc z fit a folded 1/rev of the faster damaged rotor, but one log rate cannot say which fold.
- inertia Ixx 1.395e-5, Iyy 1.436e-5, Izz 2.173e-5 kg m^2: Förster's.
- motor time constant 15 ms: a coreless 7x16 mm motor with a 47 mm propeller; Bitcraze measured
  a step from standstill to full power (25000 rpm) in about 180 ms, a large-signal bound; the
  small-signal lag around hover is shorter. The value is the one under which the closed loop
  rings as little as the real one (gyro z 5-10 Hz, gyro x/y 10-35 Hz).
- propeller radius 23.5 mm (47 mm), hub radius 2.5 mm (the preset's), blade tip density
  0.002 kg/m (tip chord about 4 mm, 0.45 mm thick, polycarbonate 1.2 g/cm^3), ``tip_loss_m``
  0.5 mm: CrazyPAD's symmetric cuts raise M3's motor output about as the full radius law predicts
  (0.70 healthy, 0.91 with 4 mm off each tip), so on a blade this small almost all of a cut counts.
- hub height 15 mm above the centre of mass (propellers on motor mounts above the board, the
  battery below it); translational drag 0.01 N s/m (an estimate for a 29 g airframe).
- residual imbalance 5e-9 kg m (0.005 g mm, a moulded propeller and a 7 mm motor rotor), small
  enough that no 1/rev line stands out, as in the healthy E8 logs. The frame is the circuit
  board, stiff at these frequencies: a rigid-body transfer (mode at 1 kHz, gains 1, no extra
  vertical coupling or yaw phase).
- broadband vibration: white up to 500 Hz (coreless-motor commutation ripple and prop wash) plus
  a broad band around 150 Hz, sized to the real flights' spectra after the firmware's filters
  (gyro x/y about 2e-6 and gyro z 6e-7 (rad/s)^2/Hz at 20-50 Hz, acc z 5e-4 (m/s^2)^2/Hz at
  5-35 Hz falling with the 30 Hz filter above).
- vertical speed estimate noise 6 mm/s (white, per vertical-loop step): the firmware's altitude
  hold acts on its Kalman filter's estimate, and the real thrust command carries that noise (a
  floor near 1e-7 /Hz from 10 to 50 Hz); the F450's vertical loop sees the true speed.
- IMU: Bosch BMI088 datasheet noise densities (accelerometer 160 ug/sqrt(Hz), gyroscope
  0.014 deg/s/sqrt(Hz)), far below the vibration. The firmware (``sensors_bmi088_bmp388.c``)
  low-passes the IMU at 1 kHz (second-order Butterworth, gyro 80 Hz, accelerometer 30 Hz) and
  the log task takes the newest filtered value every 10 ms (``imu_lpf_*_hz``, ``log_hz`` 100):
  no interval mean, so vibration above 50 Hz folds in attenuated by the filters only.
- controller: the firmware's PID controller (``platform_defaults_cf2.h``) where it maps onto the
  PX4-like one, in the converter's units (torque roll/pitch = cmd / (65535 sqrt 2), yaw =
  cmd / 65535; the firmware's rate gains act on deg/s): rate roll/pitch P 250, I 500, D 2.5 ->
  0.155, 0.309, 0.00155; rate yaw P 120, I 16.7 -> 0.105, 0.0146; the rate integrators' limit
  500 * 33.3 -> 0.18 (the yaw one, 16.7 * 166.7 -> 0.042, is not separate here: the simulator's
  yaw integrator holds the whole yaw trim, where the firmware's attitude integrator holds what its
  rate integrator cannot, the real yaw-rate setpoint sitting at -10 to -25 deg/s in the air);
  attitude P 6 on all axes (the firmware's attitude I terms, 3 and 1, are not
  simulated); gyro filter 80 Hz, which also feeds the D term (the firmware's derivative of the
  error is taken on the filtered gyro). Rate limits 720 and 400 deg/s do not bind in the
  profile. The vertical loop keeps the F450's gains (the firmware's altitude hold is a position
  loop with other units); the hover point is the model's.
- the build (drawn per airframe, as for the F450): centre of mass 1.2 mm rms off the rotors'
  centre and the battery 1 mm more per flight (the real roll trim is 0.02, or 0.05 in two of
  five flights: 1.2 and 2.7 mm of offset through 0.0153 N m per unit of roll command), motor
  tolerances 2 % (brushed micro motors vary more than the F450's), and a yaw torque of
  1.0e-3 N m rms from tilted motor mounts: the real E8 trims yaw by +0.06, which through the
  motor law is 1.0e-3 N m (8 k_Q w span, 0.0168 N m per unit of yaw command); one airframe gives
  one value, so the rms is that value. Indoor turbulence 2e-4 N m rms on roll and pitch, sized
  to the real torque commands' spread in the air and the gyro's 1-10 Hz bands.
"""

from __future__ import annotations

import math
from dataclasses import MISSING, asdict, dataclass, fields, replace

from propwatch.errors import InvalidValueError
from propwatch.vehicle import PRESETS, Vehicle

#: sensor_combined rate of the paper's Pixhawk (Hz): the log rate of vehicles that give none.
PX4_LOG_HZ = 222.0


@dataclass(frozen=True)
class SimParams:
    """Every physical and controller constant the simulator uses (SI units)."""

    mass_kg: float
    ixx: float
    iyy: float
    izz: float
    kt: float  # N/(rad/s)^2
    kq: float  # N m/(rad/s)^2
    kv_rpm_per_v: float
    battery_v: float
    loaded_speed_ratio: float  # full-throttle speed / (KV * V)
    idle_speed_ratio: float  # idle speed / full-throttle speed
    motor_tau_s: float
    hub_height_m: float
    prop_radius_m: float
    prop_hub_radius_m: float
    blade_tip_density_kg_m: float
    residual_imbalance_kg_m: float
    drag_coeff_n_s_m: float  # linear translational drag
    cg_offset_m: float  # rms horizontal offset of the airframe's centre of mass from the rotors' centre
    battery_offset_m: float  # rms extra offset per flight (battery placement)
    turbulence_torque_n_m: float  # rms disturbance torque of the air indoors (roll, pitch)
    yaw_trim_n_m: float  # rms constant yaw torque of the airframe's slightly tilted motors (arm twist)
    motor_spread: float  # rms relative spread of k_T between rotors (k_Q: twice this)
    # frame transfer to the IMU (see module docstring)
    frame_mode_hz: float
    frame_damping: float
    frame_acc_gain_xy: float
    frame_acc_gain_z: float
    frame_acc_z_coupling: float
    frame_gyro_gain_xy: float
    frame_gyro_gain_z: float
    frame_gyro_z_phase_deg: float  # phase lead of the yaw rate's 1/rev response over the rigid body's
    broadband_acc_m_s2: float  # std at hover of the broadband airframe vibration, x and y
    broadband_acc_z_m_s2: float
    broadband_cutoff_hz: float
    broadband_mode_hz: float  # frame response to the broadband excitation: a band-pass mode
    broadband_mode_damping: float
    broadband_mode_acc_m_s2: float
    broadband_mode_gyro_rad_s: float
    broadband_gyro_rad_s: float
    # sensor noise densities
    acc_noise_density: float  # m/s^2/sqrt(Hz)
    gyro_noise_density: float  # rad/s/sqrt(Hz)
    # controller (PX4 parameter values)
    att_p_roll: float
    att_p_pitch: float
    att_p_yaw: float
    rate_p_rp: float
    rate_i_rp: float
    rate_d_rp: float
    rate_p_yaw: float
    rate_i_yaw: float
    rate_int_lim: float
    rate_max_rp_deg_s: float
    rate_max_yaw_deg_s: float
    gyro_cutoff_hz: float
    dgyro_cutoff_hz: float
    vz_p: float  # vertical velocity loop, m/s^2 per m/s
    vz_i: float
    # with defaults (the F450's): a vehicle file may leave them out
    log_hz: float = PX4_LOG_HZ  # the vehicle's usual IMU log rate: what ``simulate`` logs at unless told
    # The logger. 0: PX4's, the mean of the IMU over each logging interval. Above 0: the flight
    # controller low-passes the IMU (second-order Butterworth at these cutoffs) and the log takes
    # the newest filtered sample at each logging instant, commands with it (the Crazyflie's).
    imu_lpf_acc_hz: float = 0.0
    imu_lpf_gyro_hz: float = 0.0
    tip_loss_m: float = 0.008  # outer part of a blade carrying little load (about a tip chord)
    vz_noise_m_s: float = 0.0  # white noise of the vertical speed estimate the vertical loop uses

    @property
    def weight_n(self) -> float:
        return self.mass_kg * 9.80665

    @property
    def omega_max(self) -> float:
        """Full-throttle loaded rotor speed, rad/s."""
        return self.loaded_speed_ratio * self.kv_rpm_per_v * self.battery_v * 2 * math.pi / 60

    @property
    def omega_idle(self) -> float:
        return self.idle_speed_ratio * self.omega_max

    def hover_omega(self, n_rotors: int) -> float:
        """Rotor speed at which healthy rotors carry the weight, rad/s."""
        return math.sqrt(self.weight_n / (n_rotors * self.kt))

    def hover_thrust(self, n_rotors: int) -> float:
        """Normalised thrust command at hover for healthy rotors (motor output, linear ESC)."""
        return (self.hover_omega(n_rotors) - self.omega_idle) / (self.omega_max - self.omega_idle)

    def to_dict(self) -> dict[str, float]:
        return {k: float(v) for k, v in asdict(self).items()}

    @classmethod
    def from_vehicle(cls, vehicle: Vehicle) -> SimParams:
        """Read the parameters from ``vehicle.params``; raises InvalidValueError naming what is missing."""
        names = [f.name for f in fields(cls)]
        optional = {f.name for f in fields(cls) if f.default is not MISSING}
        missing = [n for n in names if n not in vehicle.params and n not in optional]
        if missing:
            raise InvalidValueError(
                f"vehicle {vehicle.name!r} lacks simulator parameters {', '.join(missing)}: use one of "
                f"{', '.join(SIM_VEHICLES)} or give them in the vehicle file's [params] table"
            )
        p = cls(**{n: float(vehicle.params[n]) for n in names if n in vehicle.params})
        bad = [n for n in names if not math.isfinite(getattr(p, n)) or getattr(p, n) < 0]
        if bad:
            raise InvalidValueError(f"vehicle {vehicle.name!r}: parameters must be finite and >= 0: {', '.join(bad)}")
        if p.mass_kg <= 0 or p.kt <= 0 or p.prop_radius_m <= p.prop_hub_radius_m:
            raise InvalidValueError(f"vehicle {vehicle.name!r}: mass, kt and a propeller longer than its hub are required")
        if p.hover_thrust(vehicle.n_rotors) >= 0.9:
            raise InvalidValueError(
                f"vehicle {vehicle.name!r} cannot hover: needs {p.hover_omega(vehicle.n_rotors):.0f} rad/s per rotor, "
                f"motors reach {p.omega_max:.0f} rad/s"
            )
        return p


F450 = SimParams(
    mass_kg=1.5,
    ixx=0.011,
    iyy=0.011,
    izz=0.021,
    kt=1.352e-5,
    kq=0.016 * 1.352e-5,
    kv_rpm_per_v=920.0,
    battery_v=14.8,
    loaded_speed_ratio=0.8,
    idle_speed_ratio=0.2,
    motor_tau_s=0.05,
    hub_height_m=0.04,
    prop_radius_m=0.127,
    prop_hub_radius_m=0.012,
    blade_tip_density_kg_m=0.0266,
    residual_imbalance_kg_m=2.0e-6,
    drag_coeff_n_s_m=0.25,
    cg_offset_m=0.002,
    battery_offset_m=0.002,
    turbulence_torque_n_m=0.06,
    yaw_trim_n_m=0.015,
    motor_spread=0.01,
    frame_mode_hz=120.0,
    frame_damping=0.35,
    frame_acc_gain_xy=3.6,
    frame_acc_gain_z=3.6,
    frame_acc_z_coupling=1.0,
    frame_gyro_gain_xy=18.0,
    frame_gyro_gain_z=0.5,
    frame_gyro_z_phase_deg=90.0,
    broadband_acc_m_s2=1.5,
    broadband_acc_z_m_s2=5.0,
    broadband_cutoff_hz=60.0,
    broadband_mode_hz=70.0,
    broadband_mode_damping=0.25,
    broadband_mode_acc_m_s2=3.5,
    broadband_mode_gyro_rad_s=0.08,
    broadband_gyro_rad_s=0.01,
    acc_noise_density=400e-6 * 9.80665,
    gyro_noise_density=math.radians(0.005),
    att_p_roll=7.0,
    att_p_pitch=7.0,
    att_p_yaw=2.8,
    rate_p_rp=0.15,
    rate_i_rp=0.05,
    rate_d_rp=0.003,
    rate_p_yaw=0.3,
    rate_i_yaw=0.1,
    rate_int_lim=0.3,
    rate_max_rp_deg_s=220.0,
    rate_max_yaw_deg_s=200.0,
    gyro_cutoff_hz=40.0,
    dgyro_cutoff_hz=30.0,
    vz_p=4.0,
    vz_i=2.0,
)

# 2.1 kg carbon quad, 650 mm diagonal, 14x5.5 propellers, 340 KV motors on 6S. Inertia summed
# from parts like the F450. k_T, the frame transfer, the residual imbalance and the broadband
# levels are calibrated on the real logs (see the module docstring and benchmarks/check_carbon.py).
_CARBON_KT = 4.71e-5
CARBON_QUAD = replace(
    F450,
    mass_kg=2.1,
    ixx=0.032,
    iyy=0.032,
    izz=0.060,
    kt=_CARBON_KT,
    kq=0.022 * _CARBON_KT,
    kv_rpm_per_v=340.0,
    battery_v=22.2,
    motor_tau_s=0.06,
    hub_height_m=0.05,
    prop_radius_m=0.1778,
    prop_hub_radius_m=0.015,
    blade_tip_density_kg_m=0.016,
    residual_imbalance_kg_m=1.35e-5,
    frame_mode_hz=120.0,
    frame_damping=0.3,
    frame_acc_gain_xy=1.14,
    frame_acc_gain_z=8.0,
    frame_acc_z_coupling=0.074,
    frame_gyro_gain_xy=2.3,
    frame_gyro_gain_z=0.35,
    broadband_acc_m_s2=0.5,
    broadband_acc_z_m_s2=0.67,
    broadband_mode_acc_m_s2=0.5,
    broadband_gyro_rad_s=0.012,
    broadband_mode_gyro_rad_s=0.045,
    drag_coeff_n_s_m=0.35,
)

# 1.9 kg hexa-x, 550 mm diagonal, the F450's motors and propellers; hover near 77 Hz.
HEXA = replace(F450, mass_kg=1.9, ixx=0.019, iyy=0.019, izz=0.034, frame_mode_hz=110.0, drag_coeff_n_s_m=0.3)


# Crazyflie 2.1: see the module docstring for every value. Roll/pitch torque commands are
# cmd / (65535 sqrt 2), yaw cmd / 65535, thrust cmd / 65535: the converter's scale, on which the
# firmware's gains below are expressed (the firmware's rate gains act on deg/s).
_CF_DEG = 180.0 / math.pi
_CF_RP = _CF_DEG / (65535.0 * math.sqrt(2.0))
_CF_YAW = _CF_DEG / 65535.0
CRAZYFLIE = replace(
    F450,
    mass_kg=0.0288,
    ixx=1.395e-5,
    iyy=1.436e-5,
    izz=2.173e-5,
    kt=3.1582e-10 * (60 / (2 * math.pi)) ** 2,
    kq=7.9379e-12 * (60 / (2 * math.pi)) ** 2,
    kv_rpm_per_v=(0.2685 * 65535 + 4070.3) / 3.7,
    battery_v=3.7,
    loaded_speed_ratio=1.0,
    idle_speed_ratio=4070.3 / (0.2685 * 65535 + 4070.3),
    motor_tau_s=0.015,
    hub_height_m=0.015,
    prop_radius_m=0.0235,
    prop_hub_radius_m=0.0025,
    blade_tip_density_kg_m=0.002,
    residual_imbalance_kg_m=5.0e-9,
    drag_coeff_n_s_m=0.01,
    cg_offset_m=0.0012,
    battery_offset_m=0.001,
    turbulence_torque_n_m=2.0e-4,
    yaw_trim_n_m=1.0e-3,
    motor_spread=0.02,
    frame_mode_hz=1000.0,
    frame_damping=0.35,
    frame_acc_gain_xy=1.0,
    frame_acc_gain_z=1.0,
    frame_acc_z_coupling=0.0,
    frame_gyro_gain_xy=1.0,
    frame_gyro_gain_z=1.0,
    frame_gyro_z_phase_deg=0.0,
    broadband_acc_m_s2=0.6,
    broadband_acc_z_m_s2=0.6,
    broadband_cutoff_hz=500.0,
    broadband_mode_hz=150.0,
    broadband_mode_damping=0.7,
    broadband_mode_acc_m_s2=0.3,
    broadband_mode_gyro_rad_s=0.008,
    broadband_gyro_rad_s=0.007,
    acc_noise_density=160e-6 * 9.80665,
    gyro_noise_density=math.radians(0.014),
    att_p_roll=6.0,
    att_p_pitch=6.0,
    att_p_yaw=6.0,
    rate_p_rp=250.0 * _CF_RP,
    rate_i_rp=500.0 * _CF_RP,
    rate_d_rp=2.5 * _CF_RP,
    rate_p_yaw=120.0 * _CF_YAW,
    rate_i_yaw=16.7 * _CF_YAW,
    rate_int_lim=500.0 * 33.3 / (65535.0 * math.sqrt(2.0)),
    rate_max_rp_deg_s=720.0,
    rate_max_yaw_deg_s=400.0,
    gyro_cutoff_hz=80.0,
    dgyro_cutoff_hz=80.0,
    log_hz=100.0,
    imu_lpf_acc_hz=30.0,
    imu_lpf_gyro_hz=80.0,
    tip_loss_m=0.0005,
    vz_noise_m_s=0.006,
)


def _with_params(v: Vehicle, p: SimParams, name: str | None = None) -> Vehicle:
    return Vehicle(name or v.name, v.rotor_xy, v.spin, p.to_dict())


def _sim_vehicles() -> dict[str, Vehicle]:
    quad = PRESETS["paper-quad"]
    # Same numbering and spins as the paper's quad, on 0.325 m arms.
    carbon = Vehicle("carbon-quad", quad.rotor_xy * (0.325 / 0.225), quad.spin)
    return {
        # Geometry and numbering of the paper's quad (rotor 1 front-right, counter-clockwise).
        "f450": _with_params(quad, F450),
        "carbon-quad": _with_params(carbon, CARBON_QUAD),
        "hexa": _with_params(PRESETS["hexa-x"], HEXA),
        # The firmware's numbering: M1 front-right ccw, M2 rear-right cw, M3 rear-left ccw, M4 front-left cw.
        "crazyflie": _with_params(PRESETS["crazyflie"], CRAZYFLIE),
    }


#: Simulator vehicle name -> Vehicle with geometry and physical parameters.
SIM_VEHICLES: dict[str, Vehicle] = _sim_vehicles()


def sim_vehicle(vehicle: str | Vehicle) -> tuple[Vehicle, SimParams]:
    """A simulator vehicle by name (``f450``, ``carbon-quad``, ``hexa``, ``crazyflie``) or a Vehicle with params."""
    if isinstance(vehicle, str):
        if vehicle not in SIM_VEHICLES:
            raise InvalidValueError(f"unknown simulator vehicle {vehicle!r}: use one of {', '.join(SIM_VEHICLES)}")
        vehicle = SIM_VEHICLES[vehicle]
    return vehicle, SimParams.from_vehicle(vehicle)
