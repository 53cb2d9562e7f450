"""Blackbody colour: the linear sRGB colour of a black body at a temperature (a pure function).

Planck's law gives the spectral radiance of a black body at temperature T (K),

    B(lam, T) = 2 h c^2 / lam^5 / (exp(h c / (lam k T)) - 1)    [W / (m^2 sr m)]

integrated against the CIE 1931 2-degree colour-matching functions (Wyman, Sloan & Shirley 2013's
multi-lobe piecewise-gaussian fit, within about 1 % of the tabulated CMFs) from 360 to 830 nm in
1 nm steps gives its XYZ; the sRGB matrix (D65 white) takes XYZ to linear sRGB. Colours outside
the sRGB gamut (below about 1900 K the blue channel goes negative) are clipped to zero, then the
colour is normalised: to unit luminance (Y = 0.2126 R + 0.7152 G + 0.0722 B = 1, so only the hue
changes with T) or to a largest channel of 1.
"""

import numpy as np

from fx import validate
from fx.errors import ParameterError

H, C, K = 6.62607015e-34, 2.99792458e8, 1.380649e-23  # J s, m/s, J/K
WAVELENGTHS = np.arange(360.0, 831.0, 1.0)  # nm
# (weight, mean nm, sigma below the mean nm, sigma above it) of each lobe of x-bar, y-bar, z-bar
LOBES = (
    ((1.056, 599.8, 37.9, 31.0), (0.362, 442.0, 16.0, 26.7), (-0.065, 501.1, 20.4, 26.2)),
    ((0.821, 568.8, 46.9, 40.5), (0.286, 530.9, 16.3, 31.1)),
    ((1.217, 437.0, 11.8, 36.0), (0.681, 459.0, 26.0, 13.8)),
)
XYZ_TO_SRGB = np.array(
    [
        [3.2406, -1.5372, -0.4986],
        [-0.9689, 1.8758, 0.0415],
        [0.0557, -0.2040, 1.0570],
    ]
)
LUMINANCE = np.array([0.2126, 0.7152, 0.0722])  # Y of linear sRGB (D65)
LOWEST, HIGHEST = 500.0, 100000.0  # K, the temperatures accepted


def cie_cmf(wavelengths_nm) -> np.ndarray:
    """(n, 3) x-bar, y-bar, z-bar at the wavelengths (nm): the multi-lobe gaussian fit."""
    lam = np.asarray(wavelengths_nm, dtype=float)
    out = np.zeros((len(lam), 3))
    for channel, lobes in enumerate(LOBES):
        for weight, mean, below, above in lobes:
            t = (lam - mean) / np.where(lam < mean, below, above)
            out[:, channel] += weight * np.exp(-0.5 * t * t)
    return out


CMF = cie_cmf(WAVELENGTHS)


def xyz(temperature: float) -> np.ndarray:
    """The black body's CIE XYZ at `temperature` K, scaled so that Y = 1."""
    lam = WAVELENGTHS * 1e-9
    exponent = H * C / (lam * K * temperature)
    radiance = 1.0 / (lam**5 * np.expm1(exponent))  # Planck, without its constant factor
    out = radiance @ CMF
    return out / out[1]


def chromaticity(temperature: float) -> tuple:
    """The CIE 1931 (x, y) chromaticity of a black body at `temperature` K."""
    x, y, z = xyz(temperature)
    return float(x / (x + y + z)), float(y / (x + y + z))


def rgb(temperature: float, normalise: str = "luminance") -> tuple:
    """The linear sRGB colour of a black body at `temperature` K (500 to 100000), gamut-clipped to
    non-negative channels and normalised: "luminance" (Y = 1) or "max" (largest channel 1)."""
    t = validate.scalar("temperature", temperature, low=LOWEST, high=HIGHEST)
    validate.choice("normalise", normalise, ("luminance", "max"))
    color = np.maximum(XYZ_TO_SRGB @ xyz(t), 0.0)
    color = color / (color @ LUMINANCE if normalise == "luminance" else color.max())
    return tuple(float(c) for c in color)


def cooling_keys(hot: float, cool: float, count: int = 9, normalise: str = "luminance") -> tuple:
    """LifeLook colour keys ((u, (r, g, b)), ...) at `count` evenly spaced u in [0, 1] of a body
    cooling from `hot` to `cool` K, evenly in mireds (1 / T(u) = (1 - u) / hot + u / cool: equal
    steps of 1/T are about equal steps of perceived colour)."""
    if count < 2:
        raise ParameterError(f"count={count!r} is not allowed; use at least 2 keys")
    u = np.linspace(0.0, 1.0, int(count))
    temperatures = 1.0 / ((1.0 - u) / hot + u / cool)
    return tuple((float(a), rgb(t, normalise)) for a, t in zip(u, temperatures))
