"""Array layouts shared by the compiled core.

The fast path works on plain float64 arrays so that a batch of runs is a stack of
rows. This module is the one place that names each slot; every kernel, the
reference integrator and the Python shell index through these constants.

State vector ``x`` (length ``NX``), SI units, inertial frame z up:

=========  =====  ==================================================
slice      size   meaning
=========  =====  ==================================================
RQ         3      quadrotor position r_Q (m)
VQ         3      quadrotor velocity (m/s)
ROT        9      rotation R body->inertial, row-major (eq. 3)
OMG        3      body angular velocity Omega (rad/s)
RL         3      load position r_L (m)
VL         3      load velocity (m/s)
XI         3      integral of the position error (m s): the load's in the
                  transport, the quadrotor's in the pull (motor-aware controller)
CM         4      the motor-aware controller's model of the rotor speeds (rad/s)
CF         6      the motor-aware controller's command filter: the filtered thrust
                  direction and its rate (1, 1/s)
XR         3      the motor-aware controller's torque observer: its internal state,
                  body frame (N m s)
XF         1      the motor-aware controller's vertical force observer: its internal
                  state (N s)
MOT        12     OS4 only: motor states
=========  =====  ==================================================

A plug-in compiled controller with states of its own (its record's ``states``) keeps them
in ``XC .. XC + N_XC``, the motor-aware controller's slots ``CM .. XF``.
"""

from __future__ import annotations

# --- state -----------------------------------------------------------------
RQ = 0
VQ = 3
ROT = 6
OMG = 15
RL = 18
VL = 21
XI = 24  # integral of the position error (m s), integral action, 3
CM = 27  # motor-aware controller: its model of the rotor speeds (rad/s), 4
CF = 31  # motor-aware controller: command filter, thrust direction (3) and its rate (3)
XR = 37  # motor-aware controller: torque observer's state z (N m s), body frame, 3
XF = 40  # motor-aware controller: vertical force observer's state (N s), 1
NX = 41
# a plug-in compiled controller's own states (controllers/spec.py: its record's states),
# in the slots of the motor-aware controller's (CM .. XF), which no other controller uses
XC = CM
N_XC = NX - CM  # 14
MOT = 41  # OS4 only: 3 motor states per rotor (12), see models/os4.py
NX_OS4 = 53

# --- physical parameters (plant and the controller's model) ----------------
P_MQ = 0  # quadrotor mass m_Q (kg)
P_ML = 1  # load mass m_L (kg)
P_LEN = 2  # cable length L (m)
P_G = 3  # gravity g (m/s^2)
P_JXX = 4  # inertia J_Q diagonal (kg m^2)
P_JYY = 5
P_JZZ = 6
P_ARM = 7  # rotor arm d (m), eq. 1
P_CT = 8  # thrust coefficient c_T (N s^2), eq. 1
P_CD = 9  # drag-torque coefficient c_D (N m s^2), eq. 1
P_WMIN = 10  # rotor speed limits (rad/s)
P_WMAX = 11
P_ZSURF = 12  # height of the surface under the load (m)
# --- OS4 evaluation model (models/os4.py; sources in docs/model-choices.md) ---
P_RROT = 13  # rotor radius R (m)
P_SIGMA = 14  # solidity N c/(pi R)
P_THETA0 = 15  # blade pitch of incidence theta_0 (rad)
P_THETATW = 16  # blade twist theta_tw (rad)
P_LIFTSLOPE = 17  # lift slope a (1/rad)
P_CDBLADE = 18  # blade profile drag coefficient C_d
P_RHO = 19  # air density (kg/m^3)
P_AHUB = 20  # body (centre hub) area A_c (m^2)
P_CX = 21  # body drag coefficients
P_CY = 22
P_CZ = 23
P_HROT = 24  # rotor plane above the centre of mass h (m)
P_JROT = 25  # rotor (+ motor/gear) inertia J_r (kg m^2)
P_BUOY = 26  # buoyancy rho g Vol (N)
P_WINFLOW = 27  # per-rotor weight used for the inflow v1 (N), [S1]: m g / 4
P_OMH = 28  # hover speed normalising lambda and mu (rad/s), [S1]: sqrt(w / b)
P_MOTOR = 29  # MOTOR_* below
P_TAUM = 30  # first-order motor time constant (s)
P_QUANT = 31  # 1: commands quantised to the motor module's byte
P_SLO = 32  # byte <-> speed: Omega = slo * bin - shi
P_SHI = 33
P_BINMIN = 34  # byte range of the motor command
P_BINMAX = 35
P_TF = 36  # identified motor transfer function b2, b1, b0, a2, a1, a0 (6 slots)
# --- disturbances acting on the plant (never seen by the controller) ----------
P_CDA_Q = 42  # airframe drag area C_d A (m^2), design/slow models (OS4 has its own drag)
P_CDA_L = 43  # load drag area C_d A (m^2), every model
P_FAULT_ROTOR = 44  # degraded rotor 1..4 (0: none)
P_FAULT_LOSS = 45  # fraction of that rotor's thrust (and drag torque) lost, 0..1
P_FAULT_T = 46  # time the fault occurs (s)
P_INFLOW = 47  # OS4 rotor inflow, INFLOW_* below
P_MU = 48  # friction coefficient holding the resting load against the wind's drag
# --- a registered plant's own constants (models/spec.py: Plant.parameters) ------------
P_PLANT = 49  # the first of NP_PLANT slots a plant may fill with constants of its own
NP_PLANT = 8
NP = P_PLANT + NP_PLANT

MOTOR_TF = 0  # [S1] identified 3rd-order transfer function per motor
MOTOR_FIRST_ORDER = 1  # tau dOmega/dt = Omega_cmd - Omega
MOTOR_IDEAL = 2  # the commanded speed at once

INFLOW_MOMENTUM = 0  # blade element + momentum at each rotor's speed and air velocity
INFLOW_S1 = 1  # [S1]: induced velocity from the hover weight, lambda and mu over Omega_H

# --- controller gains (effective values, already divided by epsilon) -------
G_KP_Q = 0  # pull: quadrotor position, eq. 33
G_KD_Q = 1
G_KR_1 = 2  # pull: attitude, eqs. 37-42
G_KER_1 = 3
G_CR_1 = 4
G_KP_L = 5  # transport: load position, eq. 19
G_KD_L = 6
G_KL = 7  # transport: cable direction on S2, eqs. 22-31
G_KEL = 8
G_CL = 9
G_KR_2 = 10  # transport: attitude
G_KER_2 = 11
G_CR_2 = 12
G_KI_L = 13  # transport: integral gain on the load position error (1/s^3), 0 = off
G_XI_MAX = 14  # anti-windup: bound on each component of the integral (m s)
# --- the motor-aware controller (controllers/motor_aware.py); 0 under "paper" ---------
G_MOTOR_AWARE = 15  # 1: the motor-aware controller flies (lead, pull integral, ...)
G_LEAD = 16  # lead factor K on the rotor commands (1 = none), see motor_aware.py
G_TAU_M = 17  # the motor time constant the controller assumes (s)
G_KI_Q = 18  # pull: integral gain on the quadrotor position error (1/s^3)
G_XIQ_MAX = 19  # pull: anti-windup bound of that integral (m s)
G_CLIMB_LOSS = 20  # thrust the rotors lose per m/s of axial climb (N s/m), fed forward
G_CF_W = 21  # command filter natural frequency (rad/s); 0: off (the flat feedforward)
G_CF_Z = 22  # command filter damping ratio
G_LEAD_YAW = 23  # lead factor on the rotors' yaw mode (1 = none)
G_CMD_STEP = 24  # the motor command's resolution (rad/s), 0 = continuous
G_CMD_OFFSET = 25  # ... and its grid's offset: commands are k * step - offset (rad/s)
G_LIFT_RAMP = 26  # the transport's thrust is blended in from m_Q g over this time (s); 0: off
G_TOBS = 27  # bandwidth of the torque disturbance observer (rad/s); 0: off
G_TOBS_MAX = 28  # bound on each component of the torque it subtracts (N m)
G_FOBS = 29  # bandwidth of the vertical force observer (rad/s); 0: off
G_FOBS_MAX = 30  # bound on the vertical force it compensates (N)
G_SF = 31  # 1: the taut transport flies the state feedback (MA7) instead of eqs. 17-42
G_SF_K = 32  # its gain K, 4 rows of 23 (controllers/state_feedback.py COORDS), row-major
N_SF_K = 4 * 23  # ... its length
G_FOBS_PULL = G_SF_K + N_SF_K  # bandwidth of the vertical force observer in the pull (rad/s)
# --- a plug-in compiled controller's own gains (controllers/spec.py OwnGain), in the
# order its record declares them, from [controller] options; 0 for every other controller
G_OWN = G_FOBS_PULL + 1
N_OWN = 16  # at most this many
NG = G_OWN + N_OWN

# --- mission ---------------------------------------------------------------
M_RQ0 = 0  # quadrotor start (m), 3
M_RL0 = 3  # load start (m), 3
M_TPULL = 6  # pull duration (s)
M_TARGET = 7  # load target (m), 3
M_TTRANS = 10  # transport duration (s)
M_HOLD = 11  # time flown at the target after arrival (s)
M_YAW = 12  # desired yaw (rad)
M_LIFT = 13  # the transport path starts this far above the load (m): motor-aware only
M_TAKEUP_V = 14  # after the pull path, its end climbs at this speed (m/s): motor-aware only
M_TAKEUP_T = 15  # ... for at most this long (s) before the transport begins anyway
NM = 16

# --- integration settings --------------------------------------------------
S_DT = 0  # control period (s)
S_SUB = 1  # RK4 steps per control period
S_EVTOL = 2  # event time tolerance (s)
S_CHAT_N = 3  # chattering guard: events allowed ...
S_CHAT_W = 4  # ... within this window (s)
S_PROJECT = 5  # 1: project the taut state on the constraint after each step
S_DIVLIM = 6  # divergence limit on positions (m)
S_CONT = 7  # 1: evaluate the controller at every RK stage (no hold)
S_MODEL = 8  # plant model id, see MODEL_*
S_VREST = 9  # below this lift-off speed (m/s) a jerk leaves the load resting
S_TAUTTOL = 10  # at the end of the pull, a gap below this (m) counts as taut
S_CTRL = 11  # controller: CTRL_MISSION or CTRL_CUT
S_DELAY = 12  # sensor delay in control periods
S_NPOS = 13  # sensor noise standard deviations: position (m), velocity (m/s),
S_NVEL = 14  # attitude (rad), body rate (rad/s)
S_NATT = 15
S_NRATE = 16
S_SEED = 17  # seed of the sensor noise
S_WDT = 18  # sample period of the wind series (s), see disturbances.wind
S_TMAX = 19  # stop the run at this time (s) (a rollout horizon); inf: the mission's end
S_CRASH = 20  # a touchdown faster than this (m/s) into the surface is a crash
NS = 21

CTRL_MISSION = 0  # the paper's hybrid controller (controllers.mission)
CTRL_CUT = 1  # thrust cut: rotors held at their lower speed limit

MODEL_DESIGN = 0  # the paper's design model, eqs. 1-10
MODEL_SLOW = 1  # design model with ideal attitude (the paper's slow model, Sec. 4.4)
MODEL_OS4 = 2  # detailed OS4 evaluation model (models/os4.py)

# --- controller output u -----------------------------------------------------
U_W = 0  # rotor speed commands (rad/s), 4
U_UD = 4  # desired thrust magnitude U_d (N)
U_QZD = 5  # desired thrust direction q_zQ^d, 3
U_TAU = 8  # desired torque tau (N m), 3
NU = 11

# --- controller diagnostics ------------------------------------------------
D_RQD = 0  # quadrotor reference r_Q^d (m), 3 (NaN when none)
D_RLD = 3  # load reference r_L^d (m), 3 (NaN when none)
D_PSIR = 6  # psi_R (Sec. 4.3)
D_PSIL = 7  # psi_L, eq. 22 (NaN when slack)
D_VR = 8  # V_psiR, eq. 37
D_VRDOT = 9  # right side of eq. 40: -k C psi_R - k_E |E|^2
D_VL = 10  # V_psiL, eq. 25 (NaN when slack)
D_VLDOT = 11  # right side of eq. 27
D_ER = 12  # |E_psiR|
D_EL = 13  # |E_psiL|
ND = 14

# --- flags -----------------------------------------------------------------
F_PHASE = 0  # 0 pull, 1 transport
F_TAUT = 1  # 0 slack, 1 taut
F_GROUND = 2  # 1 while the load rests on the surface
F_FAULT = 3  # 1 once the motor fault has occurred (P_FAULT_*)
F_QGROUND = 4  # 1 while the quadrotor rests on the surface (its landing gear)
NF = 5

# --- events ------------------------------------------------------------------
EV_TAUT = 1  # slack -> taut, inelastic collision eqs. 9-10
EV_SLACK = 2  # taut -> slack, tension reaches zero
EV_LIFTOFF = 3  # load leaves the surface
EV_LANDING = 4  # load lands on the surface (inelastic)
EV_PHASE = 5  # pull -> transport
EV_FAULT = 6  # a rotor loses part of its thrust (P_FAULT_*)
EV_TAKEOFF = 7  # the quadrotor leaves the surface
EV_TOUCHDOWN = 8  # the quadrotor lands on the surface (inelastic; a crash above S_CRASH)
EVENT_NAMES = {
    EV_TAUT: "taut",
    EV_SLACK: "slack",
    EV_LIFTOFF: "liftoff",
    EV_LANDING: "landing",
    EV_PHASE: "phase",
    EV_FAULT: "motor fault",
    EV_TAKEOFF: "takeoff",
    EV_TOUCHDOWN: "touchdown",
}

# --- run status ----------------------------------------------------------------
ST_OK = 0
ST_DIVERGED = 1
ST_CHATTER = 2
ST_CRASHED = 3
ST_LOGFULL = 4
ST_INTERRUPTED = 5  # stopped on request (SIGTERM, Ctrl-C: progress[2] set)
STATUS_NAMES = {
    ST_OK: "ok",
    ST_DIVERGED: "diverged",
    ST_CHATTER: "chattering",
    ST_CRASHED: "crashed",
    ST_LOGFULL: "log full",
    ST_INTERRUPTED: "interrupted",
}
