"""Writes robomimic / LIBERO-style HDF5 files with h5py, independently of fdp's writer.

    write_robomimic.py good OUT      demos demo_10, demo_2, demo_1 created in that order; float64
                                     low-dim obs, float32 actions, variable-length string masks,
                                     int64 dones, no states, no per-demo task attributes
    write_robomimic.py bad_rows OUT  obs/robot0_eef_pos of demo_1 one row short
    write_robomimic.py bad_attr OUT  num_samples attribute disagrees with actions
    write_robomimic.py bad_mask OUT  mask/valid names a demo that does not exist
  hostile files (sizes a reader must check against the file before it allocates or reads):
    write_robomimic.py array_attr OUT    demo_2's num_samples is an array of 3 values
    write_robomimic.py array_str_attr OUT  demo_2's task attribute is an array of 3 strings
    write_robomimic.py mask_2d OUT       mask/train is a 2 x 2 array of strings
    write_robomimic.py overflow OUT      demo_1's obs/object declares [9, 2**61, 16] (chunked,
                                         nothing stored): its element count overflows 64 bits
    write_robomimic.py huge OUT          demo_1's obs/object declares [9, 2**34] float64
                                         (chunked, nothing stored): 1.2 TiB to read
    write_robomimic.py text_obs OUT      demo_1's obs/object holds 9 x 10 fixed strings of
                                         64 bytes: not a number type
    write_robomimic.py sparse OUT        demo_1's obs/object declares [9, 2**21] float64
                                         (chunked, nothing stored): 151 MB of fill values
                                         from a file of kilobytes
    write_robomimic.py partial OUT       demo_1's obs/object (chunked, a row per chunk) has its
                                         last row never written: it would read as zeros
    write_robomimic.py big_chunks OUT    demo_1's obs/object (extendible) in chunks of
                                         [1, 2**24] float64: 128 MiB allocated per row read
    write_robomimic.py long_mask OUT     mask/train holds 2 fixed strings of 2**30 bytes
                                         (nothing stored): 2 GiB to read a list of demo names

Values: obs/robot0_eef_pos[t, j] = 100 * i + t + j / 10, obs/object[t, j] = -(i + t * 0.5 + j),
actions[t, j] = i + t / 100 + j / 1000 for demo_<i>.
"""
import json
import sys

import h5py
import numpy as np

LENGTHS = {10: 7, 2: 5, 1: 9}


def write(path, kind):
    with h5py.File(path, "w") as f:
        data = f.create_group("data")
        data.attrs["env_args"] = json.dumps({"env_name": "Lift", "type": 1, "env_kwargs": {}})
        total = 0
        for i, n in LENGTHS.items():  # deliberately not in numeric order
            g = data.create_group("demo_%d" % i)
            t = np.arange(n, dtype=np.float64)[:, None]
            eef = 100.0 * i + t + np.arange(3)[None, :] / 10.0
            obj = -(i + t * 0.5 + np.arange(10)[None, :])
            act = (i + t / 100.0 + np.arange(7)[None, :] / 1000.0).astype(np.float32)
            if kind == "bad_rows" and i == 1:
                eef = eef[:-1]
            g.create_dataset("obs/robot0_eef_pos", data=eef)
            if kind == "overflow" and i == 1:
                g.create_dataset("obs/object", shape=(n, 2**61, 16), chunks=(1, 1, 16), dtype="f8")
            elif kind == "text_obs" and i == 1:
                g.create_dataset("obs/object", data=np.full((n, 10), b"x" * 64, dtype="S64"))
            elif kind == "sparse" and i == 1:
                g.create_dataset("obs/object", shape=(n, 2**21), chunks=(1, 1024), dtype="f8")
            elif kind == "partial" and i == 1:
                ds = g.create_dataset("obs/object", shape=obj.shape, chunks=(1, 10), dtype="f8")
                ds[: n - 1] = obj[: n - 1]
            elif kind == "big_chunks" and i == 1:
                ds = g.create_dataset("obs/object", shape=obj.shape, maxshape=(None, None),
                                      chunks=(1, 2**24), dtype="f8")
                ds[...] = obj
            elif kind == "huge" and i == 1:
                g.create_dataset("obs/object", shape=(n, 2**34), chunks=(1, 1024), dtype="f8")
            else:
                g.create_dataset("obs/object", data=obj)
            g.create_dataset("next_obs/robot0_eef_pos", data=eef)
            g.create_dataset("actions", data=act)
            g.create_dataset("rewards", data=np.zeros(n))
            g.create_dataset("dones", data=np.eye(1, n, n - 1, dtype=np.int64)[0])
            g.attrs["num_samples"] = n + (1 if kind == "bad_attr" and i == 2 else 0)
            if kind == "array_attr" and i == 2:
                g.attrs["num_samples"] = np.array([n, n, n], dtype=np.int64)
            if kind == "array_str_attr" and i == 2:
                g.attrs["task"] = np.array(["push", "reach", "door-open"], dtype=object)
            total += n
        data.attrs["total"] = total
        strings = h5py.special_dtype(vlen=str)
        valid = ["demo_2"] + (["demo_7"] if kind == "bad_mask" else [])
        train = np.array(["demo_1", "demo_10"], dtype=object)
        if kind == "mask_2d":
            train = np.array([["demo_1", "demo_10"], ["demo_1", "demo_10"]], dtype=object)
        if kind == "long_mask":
            f.create_dataset("mask/train", shape=(2,), dtype=np.dtype("S%d" % 2**30))
        else:
            f.create_dataset("mask/train", data=train, dtype=strings)
        f.create_dataset("mask/valid", data=np.array(valid, dtype=object), dtype=strings)


if __name__ == "__main__":
    write(sys.argv[2], sys.argv[1])
