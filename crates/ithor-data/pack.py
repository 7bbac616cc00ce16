#!/usr/bin/env python3
"""Packs the iTHOR scene data and the priors into this crate's archive.

Writes `data/ithor-data.tar.zst` (a plain ustar archive compressed with zstd) and
`data/SHA256SUMS` (one `sha256  path` line per packed file, `sha256sum -c` format), both beside
this script unless `--out` says otherwise. Run it only when the data changes; the Rust crate
never calls it.

Sources, either one prepared folder or the upstream checkouts (see PROVENANCE.md):

    # a folder already laid out as `ithor/{objects,layouts,assets}/` and `priors/`
    python3 pack.py --data DIR

    # the upstream repositories, checked out at the commits named in PROVENANCE.md
    python3 pack.py --rl-ai2thor CHECKOUT --alfred CHECKOUT --procthor CHECKOUT --priors DIR

`--priors` is a folder holding the five decoded priors files named in PRIORS below (JSON
decoded from objectgoalnav's HDF5 files, and objects.txt as is); with `--data` it is
`DIR/priors`. The licence texts always come from this crate's `licenses/` folder.

Needs Python 3.8+ and the `zstd` command-line tool (Debian/Ubuntu: `apt-get install zstd`).
The output is deterministic for a given zstd version (file order, names, sizes and mode are
fixed; times, owners and groups are zero), so re-packing unchanged data with the same zstd gives
the same bytes. Check a pack with:

    cd data && mkdir x && tar --zstd -xf ithor-data.tar.zst -C x && (cd x && sha256sum -c ../SHA256SUMS)
"""

import argparse
import hashlib
import io
import os
import subprocess
import sys
import tarfile
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))

# Every iTHOR scene: kitchens, living rooms, bedrooms, bathrooms.
SCENES = [n for base in (0, 200, 300, 400) for n in range(base + 1, base + 31)]

# The priors files some crate reads (agents, perception, reward-shaping).
PRIORS = [
    "c2p_prob_ithor_v3_objectgoalnav_abc023b.json",
    "mjolnir_glove_thorv1_300.json",
    "mjolnir_v1_adjacency.json",
    "mjolnir_v1_objects.txt",
    "savn_gcn_glove_map300d_83.json",
]

LICENSES = [
    "LICENSE-alfred-MIT",
    "LICENSE-objectgoalnav-MIT",
    "LICENSE-procthor-Apache-2.0",
    "LICENSE-rl_ai2thor-MIT",
]

# zstd at its strongest setting; the source size is known (a file), so the window is the
# smallest power of two above it (32 MiB), which the pure-Rust decoder handles.
ZSTD = ["zstd", "-q", "-f", "-T1", "--ultra", "-22", "--long=27"]


def plan(args):
    """(archive path, source path) pairs in archive order."""
    if args.data:
        ith = os.path.join(args.data, "ithor")
        objects = lambda n: os.path.join(ith, "objects", f"FloorPlan{n}.json")
        layouts = lambda n: os.path.join(ith, "layouts", f"FloorPlan{n}-layout.npy")
        assets = os.path.join(ith, "assets", "asset-database.json")
        priors = args.priors or os.path.join(args.data, "priors")
    else:
        missing = [f for f in ("rl_ai2thor", "alfred", "procthor", "priors") if not getattr(args, f)]
        if missing:
            sys.exit(f"pack.py: give --data, or all of the checkouts (missing: {', '.join(missing)})")
        objects = lambda n: os.path.join(
            args.rl_ai2thor, "dev", "data", "objects_metadata_samples", f"FloorPlan{n}_physics.json"
        )
        layouts = lambda n: os.path.join(args.alfred, "gen", "layouts", f"FloorPlan{n}-layout.npy")
        assets = os.path.join(args.procthor, "procthor", "databases", "asset-database.json")
        priors = args.priors
    out = [(f"ithor/objects/FloorPlan{n}.json", objects(n)) for n in SCENES]
    out += [(f"ithor/layouts/FloorPlan{n}-layout.npy", layouts(n)) for n in SCENES]
    out.append(("ithor/assets/asset-database.json", assets))
    out += [(f"priors/{f}", os.path.join(priors, f)) for f in PRIORS]
    out += [(f"licenses/{f}", os.path.join(HERE, "licenses", f)) for f in LICENSES]
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", help="a folder holding ithor/ and priors/")
    ap.add_argument("--rl-ai2thor", help="checkout of Kajiih/rl_ai2thor")
    ap.add_argument("--alfred", help="checkout of askforalfred/alfred")
    ap.add_argument("--procthor", help="checkout of allenai/procthor")
    ap.add_argument("--priors", help="folder with the decoded priors files")
    ap.add_argument("--out", default=os.path.join(HERE, "data"), help="output folder (default: data/)")
    args = ap.parse_args()

    files = plan(args)
    absent = [src for _, src in files if not os.path.isfile(src)]
    if absent:
        sys.exit("pack.py: missing source files:\n  " + "\n  ".join(absent))

    sums = []
    tar_bytes = io.BytesIO()
    with tarfile.open(fileobj=tar_bytes, mode="w", format=tarfile.USTAR_FORMAT) as tar:
        for name, src in files:
            with open(src, "rb") as f:
                data = f.read()
            info = tarfile.TarInfo(name)
            info.size = len(data)
            info.mode = 0o644
            info.mtime = 0
            info.uid = info.gid = 0
            info.uname = info.gname = ""
            tar.addfile(info, io.BytesIO(data))
            sums.append(f"{hashlib.sha256(data).hexdigest()}  {name}\n")

    os.makedirs(args.out, exist_ok=True)
    archive = os.path.join(args.out, "ithor-data.tar.zst")
    with tempfile.TemporaryDirectory() as tmp:
        raw = os.path.join(tmp, "ithor-data.tar")
        with open(raw, "wb") as f:
            f.write(tar_bytes.getvalue())
        subprocess.run(ZSTD + [raw, "-o", archive], check=True)
    with open(os.path.join(args.out, "SHA256SUMS"), "w", newline="\n") as f:
        f.writelines(sums)
    version = subprocess.run(["zstd", "--version"], capture_output=True, text=True).stdout.strip()
    print(
        f"{len(files)} files, {len(tar_bytes.getvalue())} bytes as tar, "
        f"{os.path.getsize(archive)} bytes packed ({version})"
    )


if __name__ == "__main__":
    main()
