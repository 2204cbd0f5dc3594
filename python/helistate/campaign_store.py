"""The results store of a campaign: a folder with ``campaign.json`` (the campaign's
fingerprint and size), ``runs/part-*.parquet`` (one row per run) and ``nees/part-*.parquet``
(the runs' NEES series), each part written atomically. A part of ``runs`` is written after
its ``nees`` part, so a run counts as finished only when both are complete: an interrupted
campaign leaves whole parts or nothing."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from helistate._io import atomic_binary, write_json

if TYPE_CHECKING:
    import pandas as pd

    from helistate.campaign import CampaignSpec


class ResultStore:
    """A campaign's store at ``root`` (see the module docstring)."""

    def __init__(self, root: Path) -> None:
        self.root = root
        if not (root / "campaign.json").is_file():
            raise ValueError(f"{root}: not a campaign store (no campaign.json)")

    @classmethod
    def open(cls, root: str | os.PathLike[str], campaign: CampaignSpec) -> ResultStore:
        """The store for ``campaign`` at ``root``, created if new; a store of a different
        campaign is an error rather than a silent mix."""
        path = Path(root)
        if path.exists() and not path.is_dir():
            raise ValueError(f"{path}: exists and is not a folder")
        manifest = path / "campaign.json"
        fingerprint = campaign.fingerprint()
        if manifest.is_file():
            have = json.loads(manifest.read_text()).get("fingerprint")
            if have != fingerprint:
                raise ValueError(
                    f"{path}: holds another campaign (fingerprint {have}, this one "
                    f"{fingerprint}); choose a new --out folder"
                )
        else:
            (path / "runs").mkdir(parents=True, exist_ok=True)
            (path / "nees").mkdir(parents=True, exist_ok=True)
            write_json(
                manifest,
                {
                    "fingerprint": fingerprint,
                    "runs": len(campaign.runs()),
                    "points": len(campaign.points()),
                    "sweeps": {s.field: list(s.values) for s in campaign.sweeps},
                    "seeds": campaign.seeds,
                    "entropy": campaign.entropy,
                    "feedback": list(campaign.feedback),
                    "combine": campaign.combine,
                },
            )
            campaign.base.to_toml(path / "scenario.toml")
        # A part being written when the process was killed (SIGKILL runs no cleanup) is left
        # under its temporary name; it was never a part, and the resume rewrites its runs.
        for stale in [*path.glob("runs/.*.tmp"), *path.glob("nees/.*.tmp")]:
            stale.unlink(missing_ok=True)
        return cls(path)

    def manifest(self) -> dict[str, Any]:
        """The campaign's description (``campaign.json``)."""
        out: dict[str, Any] = json.loads((self.root / "campaign.json").read_text())
        return out

    def _parts(self, kind: str) -> list[Path]:
        return sorted((self.root / kind).glob("part-*.parquet"))

    def finished_runs(self) -> set[int]:
        """Indices of the runs already stored."""
        done: set[int] = set()
        for part in self._parts("runs"):
            done.update(
                int(v) for v in pq.read_table(part, columns=["run"]).column("run").to_pylist()
            )
        return done

    def write(self, results: list[tuple[dict[str, Any], dict[str, Any]]]) -> None:
        """Stores finished runs (rows and NEES series) as one part of each table."""
        if not results:
            return
        rows = [r for r, _ in results]
        first, last = min(r["run"] for r in rows), max(r["run"] for r in rows)
        name = f"part-{first:07d}-{last:07d}.parquet"
        series = [s for _, s in results]
        nees = pa.table(
            {
                "run": pa.array(
                    np.concatenate([np.full(len(s["t"]), s["run"], dtype=np.int64) for s in series])
                ),
                "t": pa.array(np.concatenate([s["t"] for s in series])),
                "attitude": pa.array(np.concatenate([s["nees"][:, 0] for s in series])),
                "position": pa.array(np.concatenate([s["nees"][:, 1] for s in series])),
            }
        )
        _write_table(nees, self.root / "nees" / name)
        columns = {
            # The seed is a full 64-bit unsigned integer; inferred, it would overflow int64.
            k: pa.array([r[k] for r in rows], type=pa.uint64() if k == "seed" else None)
            for k in rows[0]
        }
        _write_table(pa.table(columns), self.root / "runs" / name)

    def runs(self) -> pd.DataFrame:
        """Every stored run, one row each, sorted by run index."""
        parts = self._parts("runs")
        if not parts:
            raise ValueError(f"{self.root}: no finished runs yet")
        table = pa.concat_tables([pq.read_table(p) for p in parts], promote_options="default")
        return table.to_pandas().sort_values("run", kind="stable").reset_index(drop=True)

    def nees(self) -> pd.DataFrame:
        """Every stored NEES series (columns run, t, attitude, position)."""
        parts = self._parts("nees")
        if not parts:
            raise ValueError(f"{self.root}: no finished runs yet")
        table = pa.concat_tables([pq.read_table(p) for p in parts])
        df = table.to_pandas()
        return df.sort_values(["run", "t"], kind="stable").reset_index(drop=True)


def _write_table(table: pa.Table, path: Path) -> None:
    with atomic_binary(path) as f:
        pq.write_table(table, f)
