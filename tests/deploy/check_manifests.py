#!/usr/bin/python3
"""check_manifests.py — offline checks of deploy/k8s/*.yaml and deploy/slurm/*.sbatch (no cluster here).

Parses every manifest, checks that the shard count, the index variable, the user id, the port and the
probe paths agree with each other and with deploy/Dockerfile, and prints one JSON object:
  {"errors": [...], "commands": [[argv of one `polydep map|merge` the manifests would run], ...]}
with the shell variables filled in for shard 0, so tests/api/test_deploy.c can run them for real.
Exit status 0 when there are no errors. Usage: check_manifests.py SOURCE_ROOT
"""
import glob
import json
import os
import re
import shlex
import sys

import yaml

root = sys.argv[1] if len(sys.argv) > 1 else "."
errors, commands = [], []


def err(msg):
    errors.append(msg)


def polydep_commands(script, env):
    """The `polydep map ...` / `polydep merge ...` commands of a shell script, variables expanded."""
    out = []
    lines = [ln for ln in script.split("\n") if not ln.lstrip().startswith("#")]
    script = "\n".join(re.sub(r"\s+#\s.*$", "", ln) for ln in lines)
    for k in sorted(env, key=len, reverse=True):
        script = script.replace("${%s}" % k, env[k]).replace("$%s" % k, env[k])
    lex = shlex.shlex(script.replace("\n", " ; "), posix=True, punctuation_chars=";&|")
    lex.whitespace_split = True
    lex.commenters = ""
    stmt = []
    for tok in list(lex) + [";"]:
        if tok and set(tok) <= set(";&|"):
            if len(stmt) > 1 and stmt[0] in ("polydep", "/usr/local/bin/polydep") and stmt[1] in ("map", "merge"):
                out.append(stmt[1:])
            stmt = []
        else:
            stmt.append(tok)
    return out


docker = open(os.path.join(root, "deploy/Dockerfile")).read()
m = re.search(r"--uid (\d+)", docker)
uid = int(m.group(1)) if m else None
if uid is None:
    err("Dockerfile: no useradd --uid")
if "EXPOSE 8080" not in docker:
    err("Dockerfile: EXPOSE 8080 missing")

docs = {}
for path in sorted(glob.glob(os.path.join(root, "deploy/k8s/*.yaml"))):
    try:
        for d in yaml.safe_load_all(open(path)):
            if d:
                docs[(d["kind"], d["metadata"]["name"])] = d
    except Exception as e:  # noqa: BLE001 - report any parse failure
        err("%s: %s" % (os.path.basename(path), e))


def pod(d):
    return d["spec"]["template"]["spec"]


for key in [("Deployment", "polydepd"), ("Service", "polydepd"), ("Job", "polydep-precompute"),
            ("Job", "polydep-merge"), ("PersistentVolumeClaim", "polydep-maps")]:
    if key not in docs:
        err("deploy/k8s: missing %s/%s" % key)

for (kind, name), d in docs.items():
    if kind in ("Deployment", "Job"):
        sc = pod(d).get("securityContext", {})
        if sc.get("runAsUser") != uid or not sc.get("runAsNonRoot"):
            err("%s/%s: runAsUser must be the Dockerfile's uid %s with runAsNonRoot" % (kind, name, uid))
        for c in pod(d).get("containers", []) + pod(d).get("initContainers", []):
            csc = c.get("securityContext", {})
            if csc.get("allowPrivilegeEscalation") is not False or not csc.get("readOnlyRootFilesystem"):
                err("%s/%s/%s: allowPrivilegeEscalation false and readOnlyRootFilesystem wanted" %
                    (kind, name, c["name"]))

dep = docs.get(("Deployment", "polydepd"))
if dep:
    c = pod(dep)["containers"][0]
    if c.get("readinessProbe", {}).get("httpGet", {}).get("path") != "/readyz":
        err("Deployment: readinessProbe must GET /readyz")
    if c.get("livenessProbe", {}).get("httpGet", {}).get("path") != "/healthz":
        err("Deployment: livenessProbe must GET /healthz")
    if [p["containerPort"] for p in c.get("ports", [])] != [8080] or "0.0.0.0:8080" not in c.get("args", []):
        err("Deployment: the daemon must listen on 0.0.0.0:8080 and expose containerPort 8080")

job = docs.get(("Job", "polydep-precompute"))
if job:
    spec = job["spec"]
    if spec.get("completionMode") != "Indexed":
        err("precompute Job: completionMode must be Indexed")
    script = " ".join(pod(job)["containers"][0].get("args", []))
    n = re.search(r"\bn=(\d+)", script)
    if "$JOB_COMPLETION_INDEX" not in script or '--shard "$i/$n"' not in script:
        err("precompute Job: the shard must be $JOB_COMPLETION_INDEX/n")
    if not n or int(n.group(1)) != spec.get("completions"):
        err("precompute Job: completions (%s) differs from n in --shard" % spec.get("completions"))
    shards = int(n.group(1)) if n else 1
    commands += polydep_commands(script, {"i": "0", "n": str(shards), "JOB_COMPLETION_INDEX": "0"})
    job_mesh = re.search(r"--mesh (\w+)", script)
    dep_args = pod(dep)["containers"][0].get("args", []) if dep else []
    dep_mesh = dep_args[dep_args.index("--mesh") + 1] if "--mesh" in dep_args else "standard"
    if not job_mesh or job_mesh.group(1) != dep_mesh:
        err("precompute Job --mesh differs from the Deployment's (%s): the daemons would not find the rows" % dep_mesh)

merge = docs.get(("Job", "polydep-merge"))
if merge:
    commands += polydep_commands(" ".join(pod(merge)["containers"][0].get("args", [])), {})

sb = open(os.path.join(root, "deploy/slurm/precompute.sbatch")).read()
arr = re.search(r"^#SBATCH --array=0-(\d+)", sb, re.M)
shards = re.search(r"^SHARDS=(\d+)", sb, re.M)
grid = re.search(r'^GRID=\$\{GRID:-"([^"]*)"\}', sb, re.M)
if not arr or not shards or int(arr.group(1)) + 1 != int(shards.group(1)):
    err("precompute.sbatch: --array=0-(SHARDS-1) and SHARDS disagree")
if "SLURM_ARRAY_TASK_ID" not in sb:
    err("precompute.sbatch: the shard must come from SLURM_ARRAY_TASK_ID")
mesh = re.search(r'^MESH=\$\{MESH:-(\w+)\}', sb, re.M)
if not mesh or mesh.group(1) != "standard" or "--mesh" in open(os.path.join(root, "deploy/polydepd.service")).read():
    err("precompute.sbatch: MESH must default to the systemd unit's mesh (standard, polydepd's default)")
if shards and grid and mesh:
    commands += polydep_commands(sb, {"i": "0", "SHARDS": shards.group(1), "GRID": grid.group(1), "MESH": mesh.group(1),
                                      "out": "/work/shard-0.db", "POLYDEP": "polydep", "THREADS": "1"})
commands += polydep_commands(open(os.path.join(root, "deploy/slurm/merge.sbatch")).read(),
                             {"db": "/work/polydep.db", "SHARED_DIR": "/maps", "POLYDEP": "polydep"})

print(json.dumps({"errors": errors, "commands": commands}))
sys.exit(1 if errors else 0)
