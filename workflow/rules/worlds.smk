# Helpers of the simulated tabletop twins (afa.sim.tabletop; docs/design.md "Tabletop worlds"): one set for
# every world. A world's name is its config section, the {world} wildcard and its results folder
# (results/{world}/); its dataset name is the {real} wildcard of the real branch's rules it reuses.
# Function-only (Snakemake's linter refuses rules and functions mixed in one file). WORLDS repeats the facts of
# each world's description that the DAG needs at parse time (importing the worlds would load MuJoCo on every dry
# run); tests/sim/tabletop/test_worlds_table.py holds it equal to afa.sim.tabletop.get_world(name).
WORLDS = {
    "twin": {
        "dataset": "so101_twin",
        "cameras": ["top", "wrist"],
        "fps": 10,
        "table": "table_real_world",
    },
    "kuka": {
        "dataset": "kuka_push",
        "cameras": ["top", "front"],
        "fps": 10,
        "table": "table_real_world_push",
    },
}
#: Keys renamed when the twins were unified: old -> new (refused with the new name).
RENAMED_KEYS = {"episodes": "rollouts"}
TWIN = config["twin"]
KUKA = config["kuka"]
TWIN_NAME = WORLDS["twin"]["dataset"]
KUKA_NAME = WORLDS["kuka"]["dataset"]
WORLD_RE = "|".join(WORLDS)
WORLD_DATASET_RE = "|".join(w["dataset"] for w in WORLDS.values())
WORLD_SPLIT_RE = f"({WORLD_DATASET_RE})(-test)?"
TWIN_SCENES_RE = f"{TWIN_NAME}-scenes-(id|distractors|lighting|ood)"


def _check_renamed(world):
    for old, new in RENAMED_KEYS.items():
        if config[world].get(old) is not None:
            raise ValueError(
                f"{world}.{old} is now {world}.{new} (one name for both twins, docs/design.md); "
                "rename it in your config"
            )


for _w in WORLDS:
    _check_renamed(_w)


def world_of(dataset):
    """The world whose recording is ``dataset`` (a split's name: ``so101_twin-test`` -> twin)."""
    base = dataset.removesuffix("-test")
    return next(w for w, facts in WORLDS.items() if facts["dataset"] == base)


def world_keys(*keys):
    """A rule's params: the {world} config section's ``keys`` only (a change to another key reruns nothing)."""
    return lambda wildcards: {k: config[wildcards.world][k] for k in keys}


def twin_keys(*keys):
    """The SO-101 twin's config ``keys`` only, as a rule's params."""
    return {k: TWIN[k] for k in keys}


def world_camera_keys(world):
    """The dataset key of {world}.camera, or for ``both`` the keys in the order of their views side by side
    (afa.sim.tabletop.World.views)."""
    camera = config[world]["camera"]
    views = WORLDS[world]["cameras"] if camera == "both" else [camera]
    keys = [f"observation.images.{v}" for v in views]
    return keys if len(keys) > 1 else keys[0]


def world_entry(world):
    """The real_datasets-style entry of a world's recording (built at job time: it does not exist yet)."""
    cfg = config[world]
    n, held = cfg["demos"], cfg["test_demos"]
    return {
        "name": WORLDS[world]["dataset"],
        "root": f"results/{world}/{WORLDS[world]['dataset']}",
        "camera": world_camera_keys(world),
        "fps": WORLDS[world]["fps"],
        "masks": cfg["camera"] == "top",
        "train_episodes": list(range(n - held)),
        "test_episodes": list(range(n - held, n)),
    }


def real_action_norm(wildcards):
    """Min-max joint targets for real datasets; the twin's may be offsets from the state (twin.actions)."""
    relative = wildcards.real == TWIN_NAME and TWIN["actions"] == "relative"
    return "relative" if relative else "minmax"


def world_record_output(wildcards):
    world = world_of(wildcards.split)
    return f"results/{world}/{WORLDS[world]['dataset']}/meta/info.json"


def world_import_params(wildcards):
    split = "test" if wildcards.split.endswith("-test") else "train"
    return {"entry": world_entry(world_of(wildcards.split)), "split": split}


def world_train_inputs(wildcards):
    """A world's training features and demos, and with {world}.test_demos > 0 the held-out demonstrations
    (their own layouts), whose loss the training curve records (``val_loss``); they are never trained on.
    """
    real = wildcards.real
    out = {
        "features": f"results/features/{wildcards.pvr}/{real}.h5",
        "demos": f"results/demos/{real}.h5",
    }
    if config[world_of(real)]["test_demos"] > 0:
        out["val_features"] = f"results/features/{wildcards.pvr}/{real}-test.h5"
        out["val_demos"] = f"results/demos/{real}-test.h5"
    return out


def world_policies(wildcards):
    dataset = WORLDS[wildcards.world]["dataset"]
    return [
        f"results/policies/{wildcards.pvr}/{wildcards.pooling}/{dataset}/seed{s}/policy.pt"
        for s in SEEDS
    ]


def world_eval_csvs(world):
    cfg = config[world]
    return [
        f"results/{world}/eval/{pvr}/{pooling}/{domain}.csv"
        for pvr in PVRS
        for pooling in cfg["poolings"]
        for domain in cfg["domains"]
    ]


def world_table_inputs(wildcards):
    return world_eval_csvs(world_of_table(wildcards.table))


def world_of_table(table):
    return next(w for w, facts in WORLDS.items() if facts["table"] == table)


def twin_diagnostics_inputs(wildcards):
    """What the ladder reads: the recording, both splits' demos and features (first PVR), every seed's
    policies and the in-domain rollouts (the held-out closed loop)."""
    if TWIN["test_demos"] < 1:
        raise ValueError(
            "twin_diagnostics needs held-out demonstrations: set twin.test_demos >= 1 "
            "(config/so101-twin.yaml holds 10 of its 70)"
        )
    pvr = PVRS[0]
    return {
        "dataset": f"results/twin/{TWIN_NAME}/meta/info.json",
        "demos": f"results/demos/{TWIN_NAME}.h5",
        "test_demos": f"results/demos/{TWIN_NAME}-test.h5",
        "features": f"results/features/{pvr}/{TWIN_NAME}.h5",
        "test_features": f"results/features/{pvr}/{TWIN_NAME}-test.h5",
        "policies": [
            f"results/policies/{pvr}/{pooling}/{TWIN_NAME}/seed{s}/policy.pt"
            for pooling in TWIN["poolings"]
            for s in SEEDS
        ],
        "evals": [
            f"results/twin/eval/{pvr}/{pooling}/id.csv" for pooling in TWIN["poolings"]
        ],
    }


def kuka_fig_strips():
    """(label, strip) of the first PVR's policies in the Fig. 7 counterpart's domain: ood if evaluated (its light
    is changed, as in the paper's figure), else the last domain."""
    domain = "ood" if "ood" in KUKA["domains"] else KUKA["domains"][-1]
    label = {"global": "PVR", "afa": "PVR+AFA"}
    return domain, [
        (
            f"{PVRS[0]} {label.get(p, p)}, {domain} rollout 0",
            f"results/kuka/strips/{PVRS[0]}/{p}/{domain}.png",
        )
        for p in KUKA["poolings"]
    ]
