"""A client for OSRM's Table service: tiles, retries, snapping, one matrix.

OSRM reports durations in 0.1 s and distances in 0.1 m steps; both are turned
into integers by rounding half up (floor(v + 0.5)), so 12.5 s -> 13 s. A pair
OSRM cannot route is `null` in the response and NaN here, never 0.

Large matrices are computed as blocks of `tile` sources x `tile` destinations.
With a `tile_dir`, every finished block is saved atomically as one .npy, keyed
by the exact points, so that a run whose server dies part way can be rerun and
computes only the missing blocks.
"""

from __future__ import annotations

import hashlib
import sys
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import requests
from tqdm import tqdm

from olistvrp.core.io import write_npy_atomic
from olistvrp.roads import RoadsError
from olistvrp.roads.flying import round_half_up, to_int32  # noqa: F401 (re-exported: the rounding rule of road costs)

ROUNDING = "round half up of OSRM's 0.1 s durations and 0.1 m distances: floor(v + 0.5)"


class OsrmUnavailable(RoadsError):
    """The server did not answer (refused, timed out, died) after all retries."""


class OsrmRequestError(RoadsError):
    """The server answered with an error code (e.g. TooBig, InvalidQuery)."""


@dataclass(frozen=True)
class Block:
    """One Table answer: durations (s) and distances (m) as float64, NaN where unroutable."""

    durations: np.ndarray
    distances: np.ndarray
    source_snap_m: np.ndarray
    destination_snap_m: np.ndarray


@dataclass(frozen=True)
class Matrix:
    """A full (n, n) matrix over `points`, assembled from tiles."""

    durations: np.ndarray  # float64 seconds, NaN = unroutable
    distances: np.ndarray  # float64 metres, NaN = unroutable
    snap_m: np.ndarray  # (n,) metres from each point to where OSRM snapped it
    tiles_total: int
    tiles_computed: int
    tiles_reused: int


OUTPUTS = ("flatbuffers", "json")
_FB_EXACT = 2**23  # float32 holds every 0.1 step below this many steps (838 km, 233 h)


def _tenths(values: np.ndarray) -> np.ndarray:
    """float32 answers back to OSRM's 0.1 steps as float64: exactly the numbers JSON prints."""
    return np.rint(values.astype(np.float64) * 10.0) / 10.0


class TableClient:
    """`requests` session against one OSRM server, with timeouts and retries.

    Connection failures, timeouts and 5xx answers are retried `retries` times
    with exponential backoff (backoff_s, 2*backoff_s, ...); then OsrmUnavailable.

    `output="flatbuffers"` (the default) asks for the Table service's FlatBuffers
    answer: no JSON to print on the server or to parse here, which is most of a
    big table's time. Its values are made exactly what JSON gives: durations
    and distances are float32 there, rounded back to OSRM's 0.1 steps (a block
    with values float32 cannot hold exactly is asked again as JSON:
    `json_fallbacks`); a 0 s, 0 m pair off the diagonal may be an unroutable
    one (JSON: null), so JSON is asked for those rows and columns only
    (`null_checks`); snap distances come from a JSON request with the same
    coordinates and one destination. Both JSON requests send the block's own
    coordinates: OSRM snaps every coordinate of a request the same way,
    whatever the sources and destinations.
    """

    def __init__(
        self,
        url: str,
        timeout_s: float = 120.0,
        retries: int = 3,
        backoff_s: float = 0.25,
        profile: str = "driving",
        output: str = "flatbuffers",
    ) -> None:
        if output not in OUTPUTS:
            raise ValueError(f"output must be one of {OUTPUTS}, got {output!r}")
        self.url = url.rstrip("/")
        self.timeout_s = timeout_s
        self.retries = retries
        self.backoff_s = backoff_s
        self.profile = profile
        self.output = output
        self.json_fallbacks = 0  # blocks asked again as JSON (values float32 cannot hold)
        self.null_checks = 0  # blocks with a 0 that may be null, checked with a small JSON request
        self.session = requests.Session()

    def copy(self) -> TableClient:
        """A client with the same settings and its own session (one per thread)."""
        return TableClient(self.url, self.timeout_s, self.retries, self.backoff_s, self.profile, self.output)

    def close(self) -> None:
        self.session.close()

    def __enter__(self) -> TableClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _send(self, path: str, params: dict[str, str]) -> requests.Response:
        last: str = ""
        for attempt in range(self.retries + 1):
            if attempt:
                time.sleep(self.backoff_s * 2 ** (attempt - 1))
            try:
                response = self.session.get(f"{self.url}{path}", params=params, timeout=self.timeout_s)
            except (requests.ConnectionError, requests.Timeout) as error:
                last = f"{type(error).__name__}: {str(error)[:200]}"
                continue
            if response.status_code >= 500:
                last = f"HTTP {response.status_code}: {response.text[:200]}"
                continue
            return response
        raise OsrmUnavailable(f"OSRM server at {self.url} did not answer after {self.retries + 1} tries ({last})")

    def _refuse(self, code: str | None, message: str) -> None:
        hint = " (a tile larger than the server's --max-table-size? lower --tile-size)" if code == "TooBig" else ""
        raise OsrmRequestError(f"{self.url} answered {code}: {message}{hint}")

    def _get(self, path: str, params: dict[str, str], accept: tuple[str, ...] = ("Ok",)) -> dict:
        response = self._send(path, params)
        try:
            payload = response.json()
        except ValueError:
            raise OsrmRequestError(
                f"{self.url} answered HTTP {response.status_code} with non-JSON: {response.text[:200]!r}"
            ) from None
        if payload.get("code") not in accept:
            self._refuse(payload.get("code"), payload.get("message", ""))
        return payload

    def _get_flatbuffers(self, path: str, params: dict[str, str]):
        from olistvrp.roads.fbresult import FlatBuffersError, parse_table

        response = self._send(path + ".flatbuffers", params)
        if "json" in response.headers.get("content-type", ""):  # an error said in JSON
            payload = response.json()
            self._refuse(payload.get("code"), payload.get("message", ""))
        try:
            answer = parse_table(response.content)
        except FlatBuffersError as error:
            raise OsrmRequestError(f"{self.url} answered HTTP {response.status_code}: {error}") from None
        if answer.error_code is not None:
            self._refuse(answer.error_code, answer.error_message)
        return answer

    def table(self, sources: np.ndarray, destinations: np.ndarray | None = None, output: str | None = None) -> Block:
        """Durations and distances from each of `sources` to each of `destinations` ((k, 2) lng, lat).

        Parameters
        ----------
        sources, destinations
            (k, 2) and (l, 2) lng, lat; destinations None: sources to themselves.
        output
            "flatbuffers" or "json" for this request (default: the client's); the numbers are the same.

        Returns
        -------
        Block
            float64 durations (s) and distances (m), NaN where unroutable, and the snap distances.
        """
        src = np.asarray(sources, dtype=np.float64).reshape(-1, 2)
        # OSRM wants two coordinates at least: a lone point goes in as source and destination.
        same = destinations is None and len(src) > 1
        dst = src if destinations is None else np.asarray(destinations, dtype=np.float64).reshape(-1, 2)
        coords = src if same else np.vstack([src, dst])
        params = {"annotations": "duration,distance", "generate_hints": "false"}
        if not same:
            params["sources"] = ";".join(map(str, range(len(src))))
            params["destinations"] = ";".join(map(str, range(len(src), len(coords))))
        # 6 decimals ~ 0.1 m: enough for snapping, and the same text for the same point.
        path = f"/table/v1/{self.profile}/" + ";".join(f"{lng:.6f},{lat:.6f}" for lng, lat in coords)
        if (output or self.output) == "flatbuffers":
            block = self._table_flatbuffers(path, params, len(src), len(dst), same, len(coords))
            if block is not None:
                return block
            self.json_fallbacks += 1
        payload = self._get(path, params)
        durations = np.array(payload["durations"], dtype=np.float64)  # null -> nan
        distances = np.array(payload["distances"], dtype=np.float64)
        return Block(
            durations=durations.reshape(len(src), len(dst)),
            distances=distances.reshape(len(src), len(dst)),
            source_snap_m=np.array([w["distance"] for w in payload["sources"]], dtype=np.float64),
            destination_snap_m=np.array([w["distance"] for w in payload["destinations"]], dtype=np.float64),
        )

    def _table_flatbuffers(
        self, path: str, params: dict[str, str], k: int, m: int, same: bool, n_coords: int
    ) -> Block | None:
        """The block from the FlatBuffers answer, or None where JSON must say it (values float32 cannot hold)."""
        answer = self._get_flatbuffers(path, {**params, "skip_waypoints": "true"})
        if answer.durations.shape != (k, m):
            raise OsrmRequestError(f"{self.url} answered a {answer.durations.shape} table for {k} x {m} points")
        big = max(float(np.abs(answer.durations).max(initial=0)), float(np.abs(answer.distances).max(initial=0)))
        if big * 10 >= _FB_EXACT:
            return None
        durations, distances = _tenths(answer.durations), _tenths(answer.distances)
        # FlatBuffers sends 0 for "no route": off the diagonal, a 0 s, 0 m pair may be either. JSON says
        # which, asked with the same coordinates (so the same snapping) for just those rows and columns.
        zero = (answer.durations == 0) & (answer.distances == 0)
        if same:
            np.fill_diagonal(zero, False)
        if zero.any():
            rows = np.flatnonzero(zero.any(axis=1))
            cols = np.flatnonzero(zero.any(axis=0))
            self.null_checks += 1
            check = self._get(
                path,
                {
                    **params,
                    "sources": ";".join(map(str, rows)),
                    "destinations": ";".join(map(str, cols if same else cols + k)),
                },
            )
            null = np.isnan(np.array(check["durations"], dtype=np.float64)).reshape(len(rows), len(cols))
            sub = np.ix_(rows, cols)
            unroutable = zero[sub] & null
            durations[sub] = np.where(unroutable, np.nan, durations[sub])
            distances[sub] = np.where(unroutable, np.nan, distances[sub])
        # The snaps, from JSON: every coordinate as a source, one destination (a (k + m) x 1 table).
        payload = self._get(path, {**params, "sources": ";".join(map(str, range(n_coords))), "destinations": "0"})
        snaps = np.array([w["distance"] for w in payload["sources"]], dtype=np.float64)
        return Block(
            durations=durations,
            distances=distances,
            source_snap_m=snaps[:k],
            destination_snap_m=snaps[:k] if same else snaps[k:],
        )

    def route_duration(self, a: tuple[float, float], b: tuple[float, float]) -> tuple[float, float]:
        """(duration s, distance m) of one Route query from a to b ((lng, lat) each), NaN if none: the slow way."""
        path = f"/route/v1/{self.profile}/{a[0]:.6f},{a[1]:.6f};{b[0]:.6f},{b[1]:.6f}"
        payload = self._get(
            path, {"overview": "false", "steps": "false", "generate_hints": "false"}, accept=("Ok", "NoRoute")
        )
        if payload["code"] == "NoRoute":
            return float("nan"), float("nan")  # as Table's null
        route = payload["routes"][0]
        return float(route["duration"]), float(route["distance"])

    def snap_distances(self, points: np.ndarray, chunk: int = 500) -> np.ndarray:
        """Metres from every point to the road network, from Table `sources[i].distance` (k x 1 requests).

        OSRM's snap of a source depends on the destinations asked with it, so every chunk asks for
        the same one (the first point): the distances do not depend on `chunk` (nor on a tile size)."""
        points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        out = np.empty(len(points))
        for start in range(0, len(points), chunk):
            part = points[start : start + chunk]
            out[start : start + len(part)] = self.table(part, points[:1], output="json").source_snap_m
        return out


def points_key(points: np.ndarray, tile: int, extra: str = "") -> str:
    """A short hash of the exact points and tiling: tiles of other inputs are never reused."""
    digest = hashlib.sha256(np.ascontiguousarray(points, dtype=np.float64).tobytes())
    digest.update(f"|{tile}|{extra}".encode())
    return digest.hexdigest()[:16]


def _stored_tile(
    tile_path: Path | None, snap_path: Path | None, shape: tuple[int, int]
) -> tuple[np.ndarray, np.ndarray] | None:
    """A finished tile and its row snaps, or None to compute it: absent, or damaged (then said and
    removed; tiles are a cache, so recomputing loses nothing)."""
    if tile_path is None or not tile_path.exists() or not snap_path.exists():
        return None
    try:
        block = np.load(tile_path, allow_pickle=False)
        snaps = np.load(snap_path, allow_pickle=False)
        if block.shape != (2, *shape) or snaps.shape != (shape[0],):
            raise ValueError(f"shapes {block.shape} and {snaps.shape}, expected {(2, *shape)} and {(shape[0],)}")
    except Exception as error:  # truncated or overwritten files: ValueError, EOFError, OSError
        _say_damaged(tile_path, snap_path, error)
        tile_path.unlink(missing_ok=True)
        snap_path.unlink(missing_ok=True)
        return None
    return block, snaps


def _say_damaged(tile_path: Path, snap_path: Path, error: Exception) -> None:
    print(
        f"matrices: {tile_path} or {snap_path.name} is damaged ({type(error).__name__}: {error}); "
        "recomputing that tile",
        file=sys.stderr,
    )


def _looks_stored(tile_path: Path | None, snap_path: Path | None, shape: tuple[int, int]) -> bool:
    """Whether a tile file of the right shape is there (read fully, with its row's snaps, in order later).

    A damaged one is said and removed (its row's snaps are checked when that row is read)."""
    if tile_path is None or snap_path is None or not tile_path.exists():
        return False
    try:
        found = np.load(tile_path, mmap_mode="r", allow_pickle=False).shape
        if found != (2, *shape):
            raise ValueError(f"shape {found}, expected {(2, *shape)}")
    except Exception as error:  # truncated or overwritten files: ValueError, EOFError, OSError
        _say_damaged(tile_path, snap_path, error)
        tile_path.unlink(missing_ok=True)
        return False
    return True


def full_matrix(
    client: TableClient,
    points: np.ndarray,
    tile: int = 500,
    tile_dir: Path | None = None,
    key_extra: str = "",
    progress: bool = True,
    desc: str = "table tiles",
    on_tile: Callable[[int, int], None] | None = None,
    workers: int = 1,
) -> Matrix:
    """The (n, n) matrix over `points` ((n, 2) lng, lat) in tile x tile blocks.

    `tile_dir` keeps finished blocks (`<key>/tile-<i>-<j>.npy`, shape (2, bi, bj)
    plus `snap-<i>.npy`) so that a rerun after a failure resumes. `on_tile(done,
    total)` is called after every block (the progress bar's hook). `workers` > 1
    asks for that many blocks at once (threads, one session each: osrm-routed
    answers each request on one of its threads); blocks are stored and put in
    place in order, so the result and the files do not depend on it.
    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    n = len(points)
    if tile < 1:
        raise ValueError(f"tile size must be >= 1, got {tile}")
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    starts = list(range(0, n, tile))
    folder = None
    if tile_dir is not None:
        folder = Path(tile_dir) / points_key(points, tile, key_extra)
        folder.mkdir(parents=True, exist_ok=True)
    durations = np.full((n, n), np.nan)
    distances = np.full((n, n), np.nan)
    snap = np.full(n, np.nan)
    tiles = []
    for bi, i0 in enumerate(starts):
        for bj, j0 in enumerate(starts):
            rows, cols = slice(i0, min(i0 + tile, n)), slice(j0, min(j0 + tile, n))
            tile_path = folder / f"tile-{bi}-{bj}.npy" if folder else None
            snap_path = folder / f"snap-{bi}.npy" if folder else None
            shape = (rows.stop - rows.start, cols.stop - cols.start)
            looks_stored = _looks_stored(tile_path, snap_path, shape)
            tiles.append((rows, cols, i0 == j0, tile_path, snap_path, shape, looks_stored))
    total = len(tiles)
    computed = reused = 0
    bar = tqdm(total=total, desc=desc, unit="tile", file=sys.stderr, disable=not progress or total <= 1)

    def ask(c: TableClient, rows: slice, cols: slice, diagonal: bool) -> tuple[Block, int]:
        before = c.json_fallbacks
        block = c.table(points[rows], None if diagonal else points[cols])
        return block, c.json_fallbacks - before

    pool = ThreadPoolExecutor(workers) if workers > 1 and sum(not t[6] for t in tiles) > 1 else None

    def remote(rows: slice, cols: slice, diagonal: bool) -> tuple[Block, int]:
        with client.copy() as own:
            return ask(own, rows, cols, diagonal)

    try:
        pending = {k: pool.submit(remote, *t[:3]) for k, t in enumerate(tiles) if not t[6] and pool is not None}
        for k, (rows, cols, diagonal, tile_path, snap_path, shape, looks_stored) in enumerate(tiles):
            # Read in order: a row's snap file damaged is rewritten by the row's first tile computed.
            stored = _stored_tile(tile_path, snap_path, shape) if looks_stored else None
            if stored is not None:
                durations[rows, cols], distances[rows, cols] = stored[0][0], stored[0][1]
                snap[rows] = stored[1]
                reused += 1
            else:
                if k in pending:
                    block, fallbacks = pending.pop(k).result()
                    client.json_fallbacks += fallbacks
                else:
                    block, _ = ask(client, rows, cols, diagonal)
                durations[rows, cols], distances[rows, cols] = block.durations, block.distances
                snap[rows] = block.source_snap_m
                if folder is not None:
                    if not snap_path.exists():  # a row's source snaps are the same in every tile
                        write_npy_atomic(snap_path, block.source_snap_m)
                    write_npy_atomic(tile_path, np.stack([block.durations, block.distances]))
                computed += 1
            bar.update(1)
            if on_tile is not None:
                on_tile(computed + reused, total)
    finally:
        bar.close()
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
    return Matrix(durations, distances, snap, total, computed, reused)
