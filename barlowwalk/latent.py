"""Latent space of a policy's history encoder per terrain type: a t-SNE figure and two separation scores.

    python -m barlowwalk.latent CHECKPOINT_OR_RUN [--types ...] [--level 3] [--num_envs N] [--steps S]
        [--samples 400] [--device DEV] [--out DIR]

The envs are split over the terrain types at one level (as in :mod:`barlowwalk.terrain_eval`: curricula off, one
forward command, randomization as in training) and walk one episode. Every ``--stride`` steps the actor's encoding
of its history window, ``z_t = encode(history)`` (BarlowWalk's 16-d latent; SLR's and the MLP-history baseline's
too), is kept for every env that is on the terrain of its own tile: off the flat spawn platform and not yet over the
tile's edge, so that each sample's label is the ground under the robot. ``--samples`` per type are drawn at random.

Scores (on z itself, not on the 2-D embedding):

- ``knn_accuracy``: the share of samples whose k nearest neighbours (Euclidean, k = 10) vote for the sample's
  terrain type, counting only neighbours from other envs (the samples of one env are close in time and would
  otherwise vote for each other), each vote weighted by the inverse number of candidates of its type. Chance is
  ``1 / types``.
- ``silhouette``: the mean silhouette coefficient of the terrain types (-1 to 1; 0: no separation).

The 2-D embedding is scikit-learn's t-SNE (``pip install -e '.[eval]'``), only for the figure. The paper's t-SNE
leaves out the obstacle type ("it contains the other terrains"), so ``--types`` defaults to the other five.

Writes ``latent.png`` (the embedding coloured by type), ``latent.json`` (scores, sample counts) and ``latent.pt``
(the sampled z, labels and envs) into ``--out``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch

from tron1_env.utils.config import ConfigError

from barlowwalk.terrain_eval import DEFAULT_SPEED

PAPER_TYPES = ["rough", "slope_up", "slope_down", "stairs_up", "stairs_down"]
"""The terrain types of the paper's t-SNE figure (obstacles left out)."""
DEFAULT_LEVEL = 3
SAMPLES_PER_TYPE = 400
KNN_K = 10
ENVS_PER_TYPE = {"cuda": 64, "cpu": 4}


@torch.inference_mode()
def collect_latents(env, policy, assignment, num_steps: int, stride: int = 5) -> dict[str, torch.Tensor]:
    """Run ``policy`` on the envs placed by ``assignment`` (``env.place_on_tiles``) and keep ``z_t`` every ``stride``
    steps for the envs on the terrain of their own tile.

    Returns ``z`` [M, d], ``cell`` [M] (index into ``assignment.cells``), ``env`` [M] (env index), on the device.
    """
    if not (hasattr(policy, "encode") and hasattr(policy, "get_history")):
        raise ConfigError(f"the actor {type(policy).__name__} has no history encoder (z_t): it needs encode() and "
                          f"get_history() (BarlowWalk, mlp_history, slr).")
    env.place_on_tiles(assignment.levels, assignment.cols)
    curriculum = env.terrain_curriculum
    platform = curriculum.platform_radius[assignment.levels, assignment.cols]  # [N]
    half_tile = curriculum.tile_size / 2
    all_z, keep = [], []  # every env's z at every sampled step; selected at the end (no host sync per step)
    if hasattr(policy, "reset"):
        policy.reset()
    obs = env.get_observations()
    for t in range(num_steps):
        if t % stride == 0:
            offset = curriculum.tile_offset(env.sim.qpos[:, 0:2])
            keep.append((offset > platform) & (offset < half_tile))
            all_z.append(policy.encode(policy.get_history(obs)))
        obs, _, dones, _ = env.step(policy(obs))
        if hasattr(policy, "reset"):
            policy.reset(dones)
    mask = torch.stack(keep)  # [T, N]
    env_ids = torch.arange(env.num_envs, device=env.device).expand_as(mask)[mask]
    return {"z": torch.stack(all_z)[mask], "cell": assignment.cell_ids[env_ids], "env": env_ids}


def balanced_sample(labels: torch.Tensor, per_label: int, generator: torch.Generator) -> torch.Tensor:
    """Indices of at most ``per_label`` random samples of each label (all of a label that has fewer)."""
    order = torch.randperm(labels.numel(), generator=generator, device="cpu").to(labels.device)
    shuffled = labels[order]
    rank = torch.zeros_like(shuffled)
    for value in shuffled.unique().tolist():  # a handful of labels
        mask = shuffled == value
        rank[mask] = torch.arange(int(mask.sum()), device=labels.device)
    return order[rank < per_label].sort().values


def knn_accuracy(z: torch.Tensor, labels: torch.Tensor, groups: torch.Tensor, k: int = KNN_K) -> float:
    """Share of samples whose ``k`` nearest neighbours among the samples of other ``groups`` (envs) vote for their
    label. ``z`` [M, d], ``labels`` and ``groups`` [M] int.

    Each vote is divided by how many samples of its label the sample may pick from (its own env's are left out, which
    would otherwise bias the vote against the own label), so that indistinguishable types score about ``1 / types``.
    Ties go to the smallest label.
    """
    m, num_labels = z.shape[0], int(labels.max()) + 1
    distance = torch.cdist(z.float(), z.float())
    distance.masked_fill_(groups.unsqueeze(0) == groups.unsqueeze(1), float("inf"))
    k = min(k, m - 1)
    neighbours = distance.topk(k, dim=1, largest=False).indices  # [M, k]
    valid = torch.gather(distance, 1, neighbours).isfinite()
    votes = torch.zeros(m, num_labels, device=z.device).scatter_add_(1, labels[neighbours], valid.float())
    _, group_index = groups.unique(return_inverse=True)
    per_group = torch.zeros(int(group_index.max()) + 1, num_labels, device=z.device)
    per_group.index_put_((group_index, labels), torch.ones(m, device=z.device), accumulate=True)
    pool = per_group.sum(dim=0) - per_group[group_index]  # [M, labels]: candidates of each label
    votes = votes / pool.clamp(min=1.0)
    return float((votes.argmax(dim=1) == labels).float().mean())


def silhouette(z: torch.Tensor, labels: torch.Tensor) -> float:
    """Mean silhouette coefficient ``(b - a) / max(a, b)`` of the labels (Euclidean; a sample alone in its label
    scores 0, as in scikit-learn). ``z`` [M, d], ``labels`` [M] int."""
    distance = torch.cdist(z.float(), z.float())
    classes, inverse = labels.unique(return_inverse=True)
    one_hot = torch.nn.functional.one_hot(inverse, len(classes)).float()  # [M, C]
    sums = distance @ one_hot  # [M, C]: total distance to each label's samples
    sizes = one_hot.sum(dim=0)  # [C]
    own = one_hot.bool()
    own_size = sizes[inverse]
    a = sums[own] / (own_size - 1).clamp(min=1)
    mean_other = (sums / sizes).masked_fill(own, float("inf"))
    b = mean_other.min(dim=1).values
    s = (b - a) / torch.maximum(a, b).clamp(min=1e-12)
    return float(torch.where(own_size > 1, s, torch.zeros_like(s)).mean())


def embed_tsne(z: torch.Tensor, seed: int = 0):
    """2-D t-SNE embedding (numpy [M, 2]) of ``z`` [M, d] with scikit-learn."""
    try:
        from sklearn.manifold import TSNE
    except ModuleNotFoundError:
        raise ConfigError("the t-SNE figure needs scikit-learn: pip install -e '.[eval]'") from None
    points = z.detach().cpu().double().numpy()
    perplexity = float(min(30.0, max(2.0, (len(points) - 1) / 3)))
    return TSNE(n_components=2, perplexity=perplexity, init="pca", random_state=seed).fit_transform(points)


def plot_embedding(points, labels, names: list[str], out: str | Path, title: str = "") -> None:
    """Scatter of the 2-D ``points`` coloured by terrain type ``names[labels]``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axis = plt.subplots(figsize=(6, 5), constrained_layout=True)
    labels = labels.cpu().numpy()
    for k, name in enumerate(names):
        mask = labels == k
        if mask.any():
            axis.scatter(points[mask, 0], points[mask, 1], s=6, alpha=0.7, label=name)
    axis.set_xticks([])
    axis.set_yticks([])
    axis.legend(markerscale=3, fontsize=8)
    axis.set_title(title, fontsize=9)
    figure.savefig(out, dpi=110)
    plt.close(figure)


def latent_scores(samples: dict[str, torch.Tensor], names: list[str], per_type: int, seed: int = 0) -> dict:
    """Balanced subsample of ``samples`` (from :func:`collect_latents`) and its scores: ``knn_accuracy``,
    ``silhouette``, ``chance``, ``samples`` per type; ``index`` (the subsample, a tensor). Types with fewer than
    two samples are left out; with fewer than two types left the scores are None."""
    generator = torch.Generator().manual_seed(seed)
    index = balanced_sample(samples["cell"], per_type, generator)
    labels, groups, z = samples["cell"][index], samples["env"][index], samples["z"][index]
    counts = torch.bincount(labels, minlength=len(names)).tolist()
    usable = [k for k, c in enumerate(counts) if c >= 2]
    keep = torch.isin(labels, torch.tensor(usable, device=labels.device))
    index, labels, groups, z = index[keep], labels[keep], groups[keep], z[keep]
    result = {"samples": dict(zip(names, counts)), "chance": 1.0 / max(len(usable), 1), "index": index,
              "knn_accuracy": None, "silhouette": None, "k": KNN_K}
    if len(usable) >= 2:
        result["knn_accuracy"] = knn_accuracy(z, labels, groups)
        result["silhouette"] = silhouette(z, labels)
    return result


def run_latent(
    source: str | Path,
    out_dir: str | Path,
    device: str,
    types: list[str] | None = None,
    level: int = DEFAULT_LEVEL,
    num_envs: int | None = None,
    num_steps: int | None = None,
    per_type: int = SAMPLES_PER_TYPE,
    stride: int = 5,
    speed: float = DEFAULT_SPEED,
    domain_rand: bool = True,
    push: bool = True,
    task: str | None = None,
    sets: list[str] | None = None,
    seed: int | None = None,
    figure: bool = True,
) -> dict:
    """Collect, score and (``figure``) embed the latents of checkpoint ``source``; write them into ``out_dir``.
    Returns the JSON written (scores, sample counts, settings)."""
    from barlowwalk.loading import load_policy
    from barlowwalk.terrain_eval import assign_cells, check_grid_size, eval_overrides, terrain_env_cfg

    task, _ = terrain_env_cfg(source, task, sets)
    types = list(dict.fromkeys(types or PAPER_TYPES))
    if num_envs is None:
        num_envs = ENVS_PER_TYPE["cuda" if device.startswith("cuda") else "cpu"] * len(types)
    check_grid_size(num_envs, types, [level])
    loaded = load_policy(source, device, num_envs, task=task, overrides=eval_overrides(speed, domain_rand, push),
                         sets=sets, seed=seed)
    assignment = assign_cells(loaded.env.terrain, types, [level], num_envs, device)
    samples = collect_latents(loaded.env, loaded.policy, assignment, int(num_steps or loaded.env.max_episode_length),
                              stride)
    scores = latent_scores(samples, types, per_type, seed or 0)
    index = scores.pop("index")

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    result = {**scores, "types": types, "level": level, "checkpoint": str(loaded.checkpoint),
              "iteration": loaded.iteration, "algo": loaded.run.algo, "num_envs": num_envs, "device": device,
              "steps": int(num_steps or loaded.env.max_episode_length), "stride": stride,
              "z_dim": samples["z"].shape[1]}
    torch.save({"z": samples["z"][index].cpu(), "type": samples["cell"][index].cpu(),
                "env": samples["env"][index].cpu(), "types": types}, out_dir / "latent.pt")
    if figure and scores["knn_accuracy"] is not None:
        points = embed_tsne(samples["z"][index], seed or 0)
        title = (f"{Path(loaded.checkpoint).name} ({loaded.run.algo}), level {level}: k-NN accuracy "
                 f"{scores['knn_accuracy']:.2f} (chance {scores['chance']:.2f}), silhouette {scores['silhouette']:.2f}")
        plot_embedding(points, samples["cell"][index], types, out_dir / "latent.png", title)
        result["figure"] = "latent.png"
    (out_dir / "latent.json").write_text(json.dumps(result, indent=1))
    return result


def format_result(result: dict) -> str:
    """One paragraph: the scores and the samples per type."""
    counts = ", ".join(f"{name} {n}" for name, n in result["samples"].items())
    if result["knn_accuracy"] is None:
        return f"Too few samples on the terrain to score ({counts})."
    return (f"k-NN accuracy {result['knn_accuracy']:.3f} (k = {result['k']}, neighbours from other envs; chance "
            f"{result['chance']:.3f}), silhouette {result['silhouette']:.3f}; samples: {counts}")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("source", metavar="CHECKPOINT_OR_RUN")
    parser.add_argument("--types", nargs="+", help=f"terrain types (default: the paper's {' '.join(PAPER_TYPES)})")
    parser.add_argument("--level", type=int, default=DEFAULT_LEVEL, help=f"terrain level (default {DEFAULT_LEVEL})")
    parser.add_argument("--num_envs", type=int, help="envs in all (default: 64 per type on a GPU, 4 on the CPU)")
    parser.add_argument("--steps", type=int, help="steps to run (default: one episode)")
    parser.add_argument("--stride", type=int, default=5, help="keep z every N steps (default 5)")
    parser.add_argument("--samples", type=int, default=SAMPLES_PER_TYPE, help="samples per type (default 400)")
    parser.add_argument("--speed", type=float, default=DEFAULT_SPEED, help="forward command, m/s (default 0.5)")
    parser.add_argument("--no_domain_rand", action="store_true")
    parser.add_argument("--no_push", action="store_true")
    parser.add_argument("--task", help="use this task's env config (default as terrain_eval)")
    parser.add_argument("--device", help="cuda:0, cpu, ... (default: the first GPU, else the CPU)")
    parser.add_argument("--seed", type=int)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--out", default="latent", help="output directory (default: latent)")
    args = parser.parse_args(argv)

    from barlowwalk.cli import exit_on_config_error, setup_device

    with exit_on_config_error():
        device = setup_device(args.device)
        result = run_latent(args.source, args.out, device, args.types, args.level, args.num_envs, args.steps,
                            args.samples, args.stride, args.speed, not args.no_domain_rand, not args.no_push,
                            args.task, args.set, args.seed)
    print(format_result(result))
    print(f"Wrote {Path(args.out)}/latent.{{png,json,pt}}")


if __name__ == "__main__":
    main()
