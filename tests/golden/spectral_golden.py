"""Golden values for tests/spectral.rs: scipy.signal's welch, csd and coherence on recorded test signals.

Run from the project root: python3 tests/golden/spectral_golden.py (needs numpy and scipy; it writes
tests/golden/spectral_golden.json). The signals are recorded in the file, so the Rust test reads exactly
what scipy saw. Made with scipy 1.17.1.
"""
import json

import numpy as np
import scipy
from scipy import signal

rng = np.random.default_rng(20261212)
fs = 200.0
n = 2048
x = rng.standard_normal(n)
# y: x through a resonant filter plus independent noise, so the coherence is below 1.
b, a = signal.butter(2, [4.0, 12.0], btype="bandpass", fs=fs)
y = signal.lfilter(b, a, x) + 0.3 * rng.standard_normal(n) + 0.5

configs = [
    # scipy's defaults: periodic Hann, 50 % overlap, segment mean removed.
    {"name": "hann_256_default", "window": "hann", "periodic": True, "nperseg": 256, "noverlap": 128, "detrend": True},
    # MATLAB tfestimate/mscohere style: symmetric Hamming, no detrending.
    {"name": "hamming_sym_256", "window": "hamming", "periodic": False, "nperseg": 256, "noverlap": 128, "detrend": False},
    # An odd overlap and a segment length that is not a power of two.
    {"name": "hann_200_150", "window": "hann", "periodic": True, "nperseg": 200, "noverlap": 150, "detrend": True},
]
out = {"scipy_version": scipy.__version__, "sample_rate_hz": fs, "x": x.tolist(), "y": y.tolist(), "cases": []}
for c in configs:
    win = signal.get_window(c["window"], c["nperseg"], fftbins=c["periodic"])
    kw = dict(fs=fs, window=win, nperseg=c["nperseg"], noverlap=c["noverlap"], detrend="constant" if c["detrend"] else False)
    f, pxx = signal.welch(x, **kw)
    _, pyy = signal.welch(y, **kw)
    _, pxy = signal.csd(x, y, **kw)
    _, coh = signal.coherence(x, y, **kw)
    out["cases"].append(
        {**c, "freqs_hz": f.tolist(), "pxx": pxx.tolist(), "pyy": pyy.tolist(), "pxy_re": pxy.real.tolist(),
         "pxy_im": pxy.imag.tolist(), "coherence": coh.tolist()}
    )
with open("tests/golden/spectral_golden.json", "w") as fh:
    json.dump(out, fh)
