"""scikit-learn's GaussianMixture (2 components, diagonal) on the particle sets the filter
benchmark wrote, timed the same way as our fit. Installs scikit-learn with pip if missing.

usage: python3 sklearn_gmm.py SETS.csv [OUR_P50_US]
Each row: set index, weight, the linear coordinates, the orientation's tangent vector.
"""
import subprocess
import sys
import time

try:
    import numpy as np
    from sklearn.mixture import GaussianMixture
except ImportError:
    subprocess.check_call([sys.executable, "-m", "pip", "install", "--quiet", "scikit-learn"])
    import numpy as np
    from sklearn.mixture import GaussianMixture

path = sys.argv[1]
ours = float(sys.argv[2]) if len(sys.argv) > 2 else None
data = np.loadtxt(path, delimiter=",")
times = []
for index in np.unique(data[:, 0]):
    rows = data[data[:, 0] == index]
    # GaussianMixture takes no sample weights: resample by weight, as the particle filter would.
    weights = rows[:, 1] / rows[:, 1].sum()
    picks = np.random.default_rng(int(index)).choice(len(rows), size=len(rows), p=weights)
    x = rows[picks, 2:]
    start = time.perf_counter()
    GaussianMixture(n_components=2, covariance_type="diag", reg_covar=1e-6, random_state=0).fit(x)
    times.append((time.perf_counter() - start) * 1e6)
times = np.array(times)
p50, p99 = np.percentile(times, 50), np.percentile(times, 99)
line = f"GMM fit, scikit-learn GaussianMixture (diag)       p50 {p50:8.1f} µs  p99 {p99:8.1f} µs  (n = {len(times)})"
print(line)
if ours:
    print(f"scikit-learn / ours at p50: {p50 / ours:.1f}x")
