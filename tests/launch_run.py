"""Print, per preset, a digest of its state after 12 frames and of a 128 x 96 frame drawn then, and
last the process's launches each way (fx.launch.LAUNCHES): used by test_launch.py, which runs it with
FX_TAICHI_LAUNCH=1 (every launch through Taichi's own path) and without (fx.launch's shortcut)."""

import hashlib
import json

import numpy as np

import effects
import fx
import render

FRAMES = 12


def main() -> None:
    fx.init()
    from fx import launch

    for name in effects.names():
        effect = effects.build(name, seed=0)
        for _ in range(FRAMES):
            effect.scene.advance()
        h = hashlib.sha256()
        for pool_name, pool in sorted(effect.scene.pools().items()):
            for key, value in sorted(pool.state().items()):
                h.update(f"{pool_name}.{key}".encode())
                h.update(np.ascontiguousarray(value).tobytes())
        h.update(render.renderer_for(128, 96).render(effect.scene, effect.view).tobytes())
        print(name, h.hexdigest())
    print(json.dumps(launch.LAUNCHES))


if __name__ == "__main__":
    main()
