rule evaluate:
    """Closed-loop rollouts of one policy in-domain and out-of-domain (lockstep envs, batched PVR)."""
    input:
        policy="results/policies/{pvr}/{pooling}/{task}/seed{seed}/policy.pt",
        weights=weight_inputs,
    output:
        rollouts="results/eval/{pvr}/{pooling}/{task}/seed{seed}/rollouts.csv",
        frames="results/eval/{pvr}/{pooling}/{task}/seed{seed}/frames.png",
    log:
        "logs/evaluate/{pvr}/{pooling}/{task}/seed{seed}.log",
    benchmark:
        "benchmarks/evaluate/{pvr}/{pooling}/{task}/seed{seed}.tsv"
    conda:
        "../envs/afa.yaml"
    threads: 1
    resources:
        mem_mb=6000,
        runtime=120,
        gpu=1,
    params:
        env=env_params,
        evaluate=config["evaluate"],
        weights_dir=config["weights_dir"],
    script:
        "../scripts/evaluate.py"
