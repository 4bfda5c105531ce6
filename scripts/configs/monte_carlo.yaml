# A multi-part validation grid: python scripts/monte_carlo.py scripts/configs/monte_carlo.yaml
out: runs/mc
seed: 0
trials: 500
workers: 2
parts: [rectangle, l-bracket, t-slot, star, "gear:16", "random:60:3"]
sigma: [0.3]
eps: [0.025]
noise: [uniform, gaussian]
method: [auto]
mode: swept
pose: uniform
