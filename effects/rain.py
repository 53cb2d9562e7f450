"""Rain: drops falling at terminal velocity under gusting wind, drawn as motion-blur streaks, that
splash where they hit the ground (a sub-emitter on collision), in a cool palette with depth.

A drop is pulled toward the air's velocity: a = g + k (w(t) - v). Its terminal velocity is
w + g / k, so k = g / v_t gives the wanted fall speed v_t and the drops lean with the wind.
Gravity plus this linear pull is exactly what the Exponential integrator solves at any step.

drops.sizes picks how fast they fall: "uniform", every drop at drops.fall_speed; or
"marshall-palmer", each drop with its own diameter D (DropSizes: Marshall-Palmer sizes for the
rain rate drops.rain_rate), its own terminal speed v(D) (Atlas, Srivastava and Sekhon's fit to
Gunn and Kinzer), so its own k = g / v(D) and streak length, and a streak radius and brightness
that grow with D.
"""

import math
from typing import Literal

import numpy as np

import fx
from fx.emitters import Birth, Emitter, Flight, Shape, Traits, Velocity
from fx.params import Params, field
from fx.triggers import OnCollision

G = 9.81
HEIGHT = 12.0  # m: drops are born this high, already at their terminal speed
FALLOFF = 7.0  # m from the camera: beyond it drops and splashes dim as (FALLOFF / depth)^2
COOL = ((0.55, 0.65, 0.85), (0.45, 0.55, 0.8), (0.7, 0.78, 0.95))
SODIUM = (1.0, 0.55, 0.22)  # linear RGB of a sodium street lamp
LAMP_SIDE, LAMP_HEIGHT, LAMP_STEP = 5.5, 4.5, 8.0  # m: the street's half-width, the lamps' height, their spacing
STREAK_RADIUS = 0.008  # m: a drop's streak radius (with sizes: the mean drop's in the air)

# Marshall and Palmer (1948): N(D) = N0 exp(-slope D) drops per m^3 of air per mm of diameter
MP_N0 = 8000.0  # 1/(m^3 mm)
# diameters drawn, mm: below 0.5 mm a drop is drizzle, a speck under a pixel's width here, where
# the exponential law overstates the counts most and the fall-speed fit turns to nonsense (it is
# negative below 0.07 mm); above 6 mm drops break up in the air, and Gunn and Kinzer measured none
D_MIN, D_MAX = 0.5, 6.0
# Atlas, Srivastava and Sekhon (1973): v(D) = A - B exp(-C D) m/s, D in mm (fit to Gunn and Kinzer)
FIT_A, FIT_B, FIT_C = 9.65, 10.3, 0.6


def terminal_speed(diameter_mm):
    """Terminal fall speed in still air at sea level, m/s, of a drop of diameter D mm:
    v(D) = 9.65 - 10.3 exp(-0.6 D) (Atlas, Srivastava and Sekhon 1973, a fit to Gunn and Kinzer
    1949's measurements, within 2 % of them for 0.6 <= D <= 5.8 mm)."""
    return FIT_A - FIT_B * np.exp(-FIT_C * np.asarray(diameter_mm, dtype=float))


def mp_slope(rain_rate: float) -> float:
    """Marshall-Palmer's slope, 1/mm, for a rain rate R in mm/h: 4.1 R^-0.21."""
    return 4.1 * rain_rate**-0.21


def _exp_integral(rate, lo, hi):
    """The integral of exp(-rate D) dD from lo to hi (mm)."""
    return -np.exp(-rate * lo) * np.expm1(-rate * (np.asarray(hi, dtype=float) - lo)) / rate


def _moment(n: int, rate: float, lo: float, hi: float) -> float:
    """The integral of D^n exp(-rate D) dD from lo to hi (mm^(n+1)):
    -exp(-rate D) sum_j n! / (n - j)! D^(n - j) / rate^(j + 1), between the bounds."""

    def antiderivative(d):
        terms = sum(math.factorial(n) / math.factorial(n - j) * d ** (n - j) / rate ** (j + 1) for j in range(n + 1))
        return -math.exp(-rate * d) * terms

    return antiderivative(hi) - antiderivative(lo)


class DropSizes:
    """Drop diameters for a rain rate, and what each drop's diameter sets (an Emitter's traits).

    In the air: Marshall and Palmer (1948), N(D) = N0 exp(-L D) drops per m^3 per mm of diameter,
    N0 = 8000 1/(m^3 mm), L = 4.1 R^-0.21 1/mm for a rain rate R in mm/h, truncated to
    D_MIN <= D <= D_MAX mm.

    Drawn at birth: the flux, N(D) v(D). Drops are born on a plane at a rate, so what is drawn is
    the distribution of drops that cross a plane per second, and a drop of speed v(D) stays in
    each metre of height 1 / v(D) seconds: a rate drawn as N(D) v(D) leaves N(D) in the air,
    which is what the camera sees (drawing N(D) itself would leave N(D) / v(D), twice as many of
    the smallest drops against the largest). The rate sets how many drops there are, R only
    their sizes. Each diameter solves F(D) = u F(D_MAX), F(D) = A I(L) - B I(L + C), I(s) the
    integral of exp(-s x) dx from D_MIN to D, for one uniform u per drop: from the inverse of F
    tabled at GRID diameters (to about 1e-6 mm), then NEWTON Newton steps D -= (F(D) - u F(D_MAX))
    / (exp(-L D) v(D)) (to 1e-12 mm). The same u gives the same drop on every run.

    Each drop of diameter D (mm) falls at v(D) (terminal_speed), so its coupling to the air is
    k = g / v(D) (1/s); its streak radius is radius D / <D> (m) and its brightness D^2 / <D^2>
    (light scales with the drop's cross-section), <.> the means over N(D) in the air: the mean
    drop looks like one of uniform sizes.
    """

    columns = ("coupling", "size", "color")

    def __init__(self, rain_rate: float, radius: float = STREAK_RADIUS):
        self.rain_rate, self.radius = float(rain_rate), float(radius)
        self.slope = mp_slope(self.rain_rate)
        m0, m1, m2 = (_moment(n, self.slope, D_MIN, D_MAX) for n in range(3))
        self.mean_diameter, self.mean_square = m1 / m0, m2 / m0  # over N(D), mm and mm^2
        self.number_density = MP_N0 * m0  # drops per m^3 of air
        self.mean_speed = float(self.flux_cdf(D_MAX)) / m0  # m/s, over N(D)
        self.largest_coupling = G / float(terminal_speed(D_MIN))  # 1/s: the slowest drop's
        self._grid = np.linspace(D_MIN, D_MAX, self.GRID)
        self._table, self._total = self.flux_cdf(self._grid), float(self.flux_cdf(D_MAX))

    def __repr__(self) -> str:
        return f"DropSizes(rain_rate={self.rain_rate:g})"

    def flux_cdf(self, diameter_mm):
        """The integral of exp(-L x) v(x) dx from D_MIN to D (unnormalised, m/s mm)."""
        return FIT_A * _exp_integral(self.slope, D_MIN, diameter_mm) - FIT_B * _exp_integral(
            self.slope + FIT_C, D_MIN, diameter_mm
        )

    def volume_cdf(self, diameter_mm):
        """The fraction of the drops in the air with a diameter below D mm, under N(D)."""
        return _exp_integral(self.slope, D_MIN, diameter_mm) / _exp_integral(self.slope, D_MIN, D_MAX)

    GRID, NEWTON = 4097, 2  # tabled diameters, Newton steps after the table

    def diameters(self, u) -> np.ndarray:
        """(n,) diameters in mm, drawn from the flux N(D) v(D) by inverting its CDF at u in [0, 1)."""
        target = np.asarray(u, dtype=float) * self._total
        d = np.interp(target, self._table, self._grid)
        for _ in range(self.NEWTON):
            d = np.clip(d - (self.flux_cdf(d) - target) / (np.exp(-self.slope * d) * terminal_speed(d)), D_MIN, D_MAX)
        return d

    def draw(self, u) -> Traits:
        """The traits of drops for uniform numbers u: speed v(D), coupling g / v(D), radius, brightness."""
        d = self.diameters(u)
        speed = terminal_speed(d)
        return Traits(
            speed=speed,
            coupling=G / speed,
            size=self.radius * d / self.mean_diameter,
            brightness=d * d / self.mean_square,
        )


class DropParams(Params):
    rate: float = field(1400.0, "drops per second over the whole area", "1/s", ge=0.0, le=50000.0, layout=True)
    sizes: Literal["uniform", "marshall-palmer"] = field(
        "uniform",
        "drop sizes: uniform (every drop at fall_speed) or marshall-palmer (sizes for rain_rate, each"
        " drop at its own terminal speed, streak width and brightness)",
        layout=True,
    )
    fall_speed: float = field(
        9.0, "terminal fall speed in still air (sizes = uniform)", "m/s", ge=1.0, le=30.0, layout=True
    )
    rain_rate: float = field(
        5.0, "rain rate that sets the drop sizes (sizes = marshall-palmer)", "mm/h", ge=0.5, le=100.0
    )
    area: float = field(26.0, "depth of the rain area (its width is 1.3 times that)", "m", gt=1.0, le=200.0)


class WindParams(Params):
    speed: float = field(3.0, "mean wind speed along +x", "m/s", ge=-30.0, le=30.0)
    gust: float = field(0.5, "gust strength (fraction of the wind speed)", "", ge=0.0, le=2.0)
    gust_frequency: float = field(0.3, "gust frequency", "Hz", gt=0.0, le=5.0)


class SplashParams(Params):
    count: int = field(4, "droplets per splash", "", ge=0, le=20, layout=True)
    speed: float = field(1.6, "droplet launch speed", "m/s", ge=0.0, le=10.0)


class RainLookParams(Params):
    exposure: float = field(1.0, "exposure multiplier", "", gt=0.0, le=20.0)
    energy: float = field(1.4, "light per drop (linear RGB summed over its pixels, 512 px frame)", "", ge=0.0, le=100.0)
    ground: Literal["wet", "dry", "off"] = field(
        "wet", "the ground: wet (it reflects the drops and splashes), dry, or none", "", layout=True
    )
    wetness: float = field(0.8, "how much of the light the wet ground reflects", "", ge=0.0, le=1.0)
    puddles: float = field(0.55, "fraction of the ground under standing water", "", ge=0.0, le=1.0)
    lamps: int = field(4, "street lamps each side of the road, lighting the wet ground (0: none)", "", ge=0, le=8)
    lamp_power: float = field(12.0, "light of a street lamp", "", ge=0.0, le=1000.0)


class RainParams(Params):
    """Parameters of the rain preset."""

    drops: DropParams = DropParams()
    wind: WindParams = WindParams()
    splash: SplashParams = SplashParams()
    look: RainLookParams = RainLookParams()


# the largest position error accepted for any drop or droplet at a frame time: 0.25 px at the camera
ACCURACY = fx.Accuracy(tolerance_m=0.01, integrator="exponential", substeps="auto")


def build_scene(params: RainParams, seed: int = 0, fps: float = 30.0, integrator=None) -> fx.Scene:
    dt = 1.0 / fps
    d, w, sp = params.drops, params.wind, params.splash
    sizes = DropSizes(d.rain_rate) if d.sizes == "marshall-palmer" else None
    # uniform: one speed; sizes: the slowest drop's (the largest coupling, the longest fall), so
    # the pool holds the drops of any rain rate and the rain rate stays a value
    slowest = d.fall_speed if sizes is None else float(terminal_speed(D_MIN))
    coupling = G / slowest
    fall_time = HEIGHT / slowest
    columns = ["tint", "color"] if sizes is None else ["tint", "color", "size", "coupling"]
    drops = fx.Particles(int(d.rate * (fall_time + 0.5)) + 256, columns=columns, name="drops")
    splashes = fx.Particles(max(64, int(d.rate * sp.count * 0.5)), columns=["tint", "color"], name="splashes")
    wind = fx.Wind(
        (w.speed, 0.0, 0.0),
        coupling=coupling,
        gust=w.gust,
        gust_frequency=w.gust_frequency,
        per_particle=None if sizes is None else drops,
    )
    sims = [
        ACCURACY.simulation(drops, [fx.Gravity((0, -G, 0)), wind], dt, integrator),
        ACCURACY.simulation(splashes, [fx.Gravity((0, -G, 0))], dt, integrator),
    ]
    splash = Emitter(
        splashes,
        "splashes",
        key=2,
        seed=seed,
        velocity=Velocity((0, 1, 0), 60.0, (0.5 * sp.speed, sp.speed)),
        birth=Birth(life=(0.18, 0.35), tints=((0.8, 0.85, 1.0),)),
        flight=Flight((0.0, -G, 0.0)),
        triggers=[OnCollision(drops, sp.count)],
    )  # drops that reach the ground splash there
    # drops are born moving with the mean air, so they fall straight into their lean
    rain = Emitter(
        drops,
        "drops",
        key=1,
        seed=seed,
        rate=d.rate,
        shape=Shape.box((0.0, HEIGHT, -d.area / 2 + 6.0), (d.area * 1.3, 0.5, d.area)),
        velocity=Velocity((0, -1, 0), 0.0, (d.fall_speed, d.fall_speed), base=(w.speed, 0.0, 0.0)),
        birth=Birth(life=(3 * fall_time, 3 * fall_time), tints=COOL),
        flight=Flight((0.0, -G, 0.0), coupling, (w.speed, 0.0, 0.0)),
        traits=sizes,
    )
    return fx.Scene(sims, [splash, rain], fps=fps)


def build_view(params: RainParams, scene: fx.Scene):
    import render  # here, not at the top: simulating a preset never loads the renderer

    pools, energy = scene.pools(), params.look.energy
    layers = [
        # lit, not glowing: the far drops and splashes send less light (no bright band at the horizon)
        render.Streaks(
            pools["drops"],
            color=render.PER_PARTICLE,
            energy=energy,
            radius=render.PER_PARTICLE if "size" in pools["drops"].columns else STREAK_RADIUS,  # drop sizes
            shutter=1.0,
            falloff=FALLOFF,
        ),
        render.Points(pools["splashes"], color=render.PER_PARTICLE, energy=0.5 * energy, radius=0.01, falloff=FALLOFF),
    ]
    look = params.look
    # pairs of lamps down the street, one each side, every LAMP_STEP m into the rain
    lamps = tuple((side * LAMP_SIDE, LAMP_HEIGHT, 2.0 - LAMP_STEP * k) for k in range(look.lamps) for side in (-1, 1))
    if look.ground != "off":
        # dark asphalt under a night sky: what it shows is mostly the light it reflects
        ground = render.Floor(
            color=(0.05, 0.055, 0.065),
            pattern="plain",
            grain=0.5,
            light=(0.2, 1.0, -0.3),
            key=0.25,
            ambient=0.6,
            fade=28.0,
            wet=look.wetness if look.ground == "wet" else 0.0,
            puddles=look.puddles,
            puddle_size=2.5,
            reflections=look.ground == "wet",
            lamps=lamps,
            lamp_color=SODIUM,
            lamp_power=look.lamp_power,
            gloss=2000.0,
        )
        layers.insert(0, ground)
    layers.append(render.Lamps(lamps, color=SODIUM, energy=look.lamp_power, radius=0.05))
    camera = render.Camera(eye=(0.0, 2.2, 9.0), target=(0.0, 0.9, -4.0), fov=62.0)
    look = render.Look(
        background_top=(0.008, 0.01, 0.018),
        background_bottom=(0.07, 0.075, 0.095),
        bloom=0.25,
        bloom_threshold=0.6,
        exposure=params.look.exposure,
    )
    return render.View(layers, camera, look)


PRESET = fx.Preset(
    name="rain",
    summary="streaking drops at terminal velocity in gusting wind, splashing on the ground",
    params=RainParams,
    scene=build_scene,
    view=build_view,
    frames=90,
    accuracy=ACCURACY,
    bench=fx.BenchSample({"drops.rate": 300.0}),
    regression=fx.Regression(
        {"drops.rate": 200.0}, frames=(20, 50), pos_atol=1e-4, vel_atol=1e-4, resume_at=38, fps_pos_atol=3e-2
    ),
    pools=("drops", "splashes"),
    emitters=("splashes", "drops"),
    looks={
        "ground": {"with": {"look.ground": "dry"}, "without": {"look.ground": "off"}},
        "wet reflections": {"off": {"look.ground": "dry"}},
        "street lamps": {"off": {"look.lamps": 0}},
        "drop sizes": {"on": {"drops.sizes": "marshall-palmer"}},
    },
)
