"""Side-by-side speed baseline: JSBSim stepping a minimal ornithopter-sized model.

What it measures
    Wall-clock microseconds per JSBSim time step (FGFDMExec.run()) for a minimal
    13.6 g aircraft whose only aerodynamics are three 3-D tables (axial force,
    normal force, pitching moment), each 6 x 17 x 7 breakpoints over
    (duty cycle 50..100 %, alpha -70..90 deg in rad, airspeed 0..3 m/s in ft/s),
    i.e. the same table shape as ornithopter's model. dt = 1 ms (1000 Hz),
    15,000 steps (a 15 s flight) per repeat, started in air at 0.85 m/s forward,
    pitch 40 deg, altitude 100 m. No engine, no FCS, one ground contact point
    (JSBSim requires one; it never touches at 100 m): the
    forces come from the tables only.

    Two loops are timed:
      * "run only"  -- fdm.run() in a tight Python loop (the fair figure; it is the
        one reported in the JSON line as us_per_step_*),
      * "run+reads" -- fdm.run() plus three property reads per step (alpha, vt,
        theta), as a user logging a trajectory from Python would do.
    A per-call Python binding overhead estimate (a trivial getter,
    fdm.get_sim_time()) is also printed to stderr.

    The aircraft XML is written into a temporary directory by this script.

How to run (from the repository root)
    pip install jsbsim && python3 benches_peers/jsbsim_baseline.py

Output
    Details on stderr; one line of JSON on stdout:
    {"jsbsim_version":..., "us_per_step_mean":..., "us_per_step_min":...,
     "steps":..., "repeats":..., ...}
"""

import json
import math
import os
import platform
import statistics
import sys
import tempfile
import time

import jsbsim

STEPS = 15_000
REPEATS = 7
DT = 0.001

# ---- unit conversions (JSBSim wants slug / slug ft^2 / lbf / ft-lbf / ft) ----
KG_TO_LBS = 2.2046226218  # weight in lbs for a mass in kg (1 g)
KGM2_TO_SLUGFT2 = 0.7375621493
N_TO_LBF = 0.2248089431
NM_TO_FTLBF = 0.7375621493
M_TO_FT = 1.0 / 0.3048

MASS_KG = 0.0136
IXX, IYY, IZZ = 1.0e-5, 3.0e-5, 2.5e-5  # kg m^2

DUTY = [50, 60, 70, 80, 90, 100]  # percent
ALPHA_DEG = list(range(-70, 91, 10))  # 17 values
SPEED_MS = [0.5 * i for i in range(7)]  # 0..3 m/s


def _table_xml(name, fn, unit_scale):
    """3-D JSBSim table: row = alpha, column = airspeed (ft/s), table = duty."""
    alpha_rad = [math.radians(a) for a in ALPHA_DEG]
    vt_fps = [v * M_TO_FT for v in SPEED_MS]
    out = [f'    <function name="aero/{name}">', "      <table>",
           '        <independentVar lookup="row">aero/alpha-rad</independentVar>',
           '        <independentVar lookup="column">velocities/vt-fps</independentVar>',
           '        <independentVar lookup="table">fcs/duty-pct</independentVar>']
    for d in DUTY:
        out.append(f'        <tableData breakPoint="{d}">')
        out.append("                 " + " ".join(f"{v:12.6f}" for v in vt_fps))
        for a_deg, a in zip(ALPHA_DEG, alpha_rad):
            vals = [fn(d, a, v) * unit_scale for v in SPEED_MS]
            out.append(f"          {a:9.6f} " + " ".join(f"{x:12.6e}" for x in vals))
        out.append("        </tableData>")
    out += ["      </table>", "    </function>"]
    return "\n".join(out)


# Smooth made-up aerodynamics of the right magnitude (SI: N, N m).
def _axial_n(d, a, v):  # JSBSim AXIAL: positive = aft (drag-like)
    thrust = 0.04 + 0.06 * (d - 50) / 50.0
    return -thrust + 0.02 * v * v * (1.0 + math.sin(a) ** 2)


def _normal_n(d, a, v):  # JSBSim NORMAL: positive = up (lift-like)
    return 0.10 * (0.4 + 0.6 * (d - 50) / 50.0) + 0.03 * v * v * math.sin(2 * a)


def _pitch_nm(d, a, v):  # restoring moment about alpha ~ 20 deg
    return -2.0e-3 * math.sin(a - math.radians(20)) * (0.3 + v / 3.0) - 1.0e-4 * (d - 75) / 25.0


def aircraft_xml():
    w_lbs = MASS_KG * KG_TO_LBS
    ixx, iyy, izz = (i * KGM2_TO_SLUGFT2 for i in (IXX, IYY, IZZ))
    return f"""<?xml version="1.0"?>
<fdm_config name="orni" version="2.0" release="ALPHA">
  <fileheader><author>benches_peers</author><description>13.6 g ornithopter-sized table model</description></fileheader>
  <metrics>
    <wingarea unit="FT2"> 0.3 </wingarea>
    <wingspan unit="FT"> 0.85 </wingspan>
    <chord unit="FT"> 0.35 </chord>
    <location name="AERORP" unit="IN"> <x>0</x> <y>0</y> <z>0</z> </location>
    <location name="EYEPOINT" unit="IN"> <x>0</x> <y>0</y> <z>0</z> </location>
    <location name="VRP" unit="IN"> <x>0</x> <y>0</y> <z>0</z> </location>
  </metrics>
  <mass_balance>
    <ixx unit="SLUG*FT2"> {ixx:.6e} </ixx>
    <iyy unit="SLUG*FT2"> {iyy:.6e} </iyy>
    <izz unit="SLUG*FT2"> {izz:.6e} </izz>
    <emptywt unit="LBS"> {w_lbs:.6e} </emptywt>
    <location name="CG" unit="IN"> <x>0</x> <y>0</y> <z>0</z> </location>
  </mass_balance>
  <ground_reactions>
    <!-- JSBSim refuses a model without ground_reactions; one structure point, never touched at 100 m. -->
    <contact type="STRUCTURE" name="BELLY">
      <location unit="IN"> <x>0</x> <y>0</y> <z>-0.5</z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <spring_coeff unit="LBS/FT"> 1.0 </spring_coeff>
      <damping_coeff unit="LBS/FT/SEC"> 0.1 </damping_coeff>
    </contact>
  </ground_reactions>
  <aerodynamics>
    <property value="75">fcs/duty-pct</property>
    <axis name="AXIAL">
{_table_xml("axial_lbf", _axial_n, N_TO_LBF)}
    </axis>
    <axis name="NORMAL">
{_table_xml("normal_lbf", _normal_n, N_TO_LBF)}
    </axis>
    <axis name="PITCH">
{_table_xml("pitch_ftlbf", _pitch_nm, NM_TO_FTLBF)}
    </axis>
  </aerodynamics>
</fdm_config>
"""


def reset_xml():
    return f"""<?xml version="1.0"?>
<initialize name="reset00">
  <ubody unit="FT/SEC"> {0.85 * M_TO_FT:.6f} </ubody>
  <vbody unit="FT/SEC"> 0.0 </vbody>
  <wbody unit="FT/SEC"> 0.0 </wbody>
  <theta unit="DEG"> 40.0 </theta>
  <phi unit="DEG"> 0.0 </phi>
  <psi unit="DEG"> 0.0 </psi>
  <altitude unit="M"> 100.0 </altitude>
  <latitude unit="DEG"> 0.0 </latitude>
  <longitude unit="DEG"> 0.0 </longitude>
</initialize>
"""


def make_fdm(root):
    os.environ.setdefault("JSBSIM_DEBUG", "0")  # keep the C++ banner off stdout (stdout = one JSON line)
    fdm = jsbsim.FGFDMExec(root, None)
    fdm.set_debug_level(0)
    if not fdm.load_model("orni"):
        raise RuntimeError("JSBSim failed to load the model")
    fdm.set_dt(DT)
    fdm.load_ic("reset00", True)
    if not fdm.run_ic():
        raise RuntimeError("JSBSim run_ic failed")
    return fdm


def state(fdm):
    return {k: fdm[k] for k in ("simulation/sim-time-sec", "velocities/vt-fps", "aero/alpha-deg",
                                "attitude/theta-deg", "position/h-sl-ft", "velocities/u-fps",
                                "velocities/w-fps", "velocities/q-rad_sec", "aero/axial_lbf", "aero/normal_lbf",
                                "aero/pitch_ftlbf")}


def main():
    log = lambda *a: print(*a, file=sys.stderr)
    with tempfile.TemporaryDirectory() as root:
        os.makedirs(os.path.join(root, "aircraft", "orni"))
        with open(os.path.join(root, "aircraft", "orni", "orni.xml"), "w") as f:
            f.write(aircraft_xml())
        with open(os.path.join(root, "aircraft", "orni", "reset00.xml"), "w") as f:
            f.write(reset_xml())

        fdm = make_fdm(root)
        s0 = state(fdm)
        run = fdm.run
        for _ in range(STEPS):
            run()
        s1 = state(fdm)
        log("state at t=0 :", s0)
        log("state at t=15:", s1)
        bad = [k for k, v in s1.items() if not math.isfinite(v)]
        if bad:
            raise RuntimeError(f"non-finite state after run: {bad}")

        def time_loop(with_reads):
            res = []
            for _ in range(REPEATS):
                fdm.reset_to_initial_conditions(0)
                run = fdm.run
                if with_reads:
                    t = time.perf_counter()
                    for _ in range(STEPS):
                        run()
                        fdm["aero/alpha-rad"]; fdm["velocities/vt-fps"]; fdm["attitude/theta-rad"]
                    t = time.perf_counter() - t
                else:
                    t = time.perf_counter()
                    for _ in range(STEPS):
                        run()
                    t = time.perf_counter() - t
                res.append(t / STEPS * 1e6)
            return res

        time_loop(False)  # warm-up
        only = time_loop(False)
        reads = time_loop(True)

        # Python->C++ call overhead proxy: a trivial getter in the same loop shape.
        g = fdm.get_sim_time
        t = time.perf_counter()
        for _ in range(STEPS):
            g()
        overhead = (time.perf_counter() - t) / STEPS * 1e6

        log("run only   us/step:", [round(x, 3) for x in only])
        log("run+reads  us/step:", [round(x, 3) for x in reads])
        log(f"trivial binding call: {overhead:.3f} us")

    print(json.dumps({
        "jsbsim_version": jsbsim.__version__,
        "python_version": platform.python_version(),
        "us_per_step_mean": round(statistics.mean(only), 3),
        "us_per_step_min": round(min(only), 3),
        "us_per_step_max": round(max(only), 3),
        "us_per_step_stdev": round(statistics.stdev(only), 3),
        "us_per_step_with_reads_mean": round(statistics.mean(reads), 3),
        "us_per_binding_call": round(overhead, 3),
        "steps": STEPS,
        "repeats": REPEATS,
        "dt": DT,
    }))


if __name__ == "__main__":
    main()
