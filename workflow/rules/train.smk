if config["train"]["multi_seed"]:

    rule train:
        """Behaviour cloning of every seed of a (PVR, pooling, task) together in one process."""
        input:
            unpack(val_inputs),
            features="results/features/{pvr}/{task}.h5",
            demos="results/demos/{task}.h5",
        output:
            policies=expand(
                "results/policies/{{pvr}}/{{pooling}}/{{task}}/seed{seed}/policy.pt",
                seed=SEEDS,
            ),
            curves=expand(
                "results/policies/{{pvr}}/{{pooling}}/{{task}}/seed{seed}/train_curve.csv",
                seed=SEEDS,
            ),
            plots=expand(
                "results/policies/{{pvr}}/{{pooling}}/{{task}}/seed{seed}/train_curve.png",
                seed=SEEDS,
            ),
        log:
            "logs/train/{pvr}/{pooling}/{task}.log",
        benchmark:
            "benchmarks/train/{pvr}/{pooling}/{task}.tsv"
        conda:
            "../envs/afa.yaml"
        threads: 1
        resources:
            mem_mb=TRAIN_MEM_MB,
            runtime=TRAIN_RUNTIME,
            gpu=1,
            cpus_per_task=CPUS,
            slurm_partition=GPU_PARTITION,
            slurm_account=slurm_account(),
        params:
            seeds=SEEDS,
            train=config["train"],
            pooling_params=pooling_params,
        script:
            "../scripts/train.py"

else:

    rule train:
        """Behaviour cloning of one seed of a (PVR, pooling, task)."""
        input:
            unpack(val_inputs),
            features="results/features/{pvr}/{task}.h5",
            demos="results/demos/{task}.h5",
        output:
            policies=["results/policies/{pvr}/{pooling}/{task}/seed{seed}/policy.pt"],
            curves=[
                "results/policies/{pvr}/{pooling}/{task}/seed{seed}/train_curve.csv"
            ],
            plots=["results/policies/{pvr}/{pooling}/{task}/seed{seed}/train_curve.png"],
        log:
            "logs/train/{pvr}/{pooling}/{task}/seed{seed}.log",
        benchmark:
            "benchmarks/train/{pvr}/{pooling}/{task}/seed{seed}.tsv"
        conda:
            "../envs/afa.yaml"
        threads: 1
        resources:
            mem_mb=TRAIN_MEM_MB,
            runtime=TRAIN_RUNTIME,
            gpu=1,
            cpus_per_task=CPUS,
            slurm_partition=GPU_PARTITION,
            slurm_account=slurm_account(),
        params:
            seeds=lambda wc: [int(wc.seed)],
            train=config["train"],
            pooling_params=pooling_params,
        script:
            "../scripts/train.py"
