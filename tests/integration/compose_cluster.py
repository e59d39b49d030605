"""docker-compose's cluster profile as docker-compose itself resolves it: PostgreSQL, two
stations on one postgresql:// database, each with its own server id, var volume and public URL
(the proxy port that reaches it), and the proxy publishing both ports; nginx's configuration
sends each port to its station.

usage: compose_cluster.py REPO"""
import os
import re
import subprocess
import sys

import yaml


def main(repo):
    env = dict(os.environ, REACH_PG_PASSWORD="secret", REACH_HOST="reach.lab")
    r = subprocess.run(["docker-compose", "-f", os.path.join(repo, "docker-compose.yml"), "--profile", "cluster", "config"],
                       capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr
    services = yaml.safe_load(r.stdout)["services"]
    for name in ("postgres", "reach-a", "reach-b", "cluster-proxy"):
        assert name in services and "cluster" in services[name].get("profiles", []), "no %s in the cluster profile" % name
    seen = {}
    for name in ("reach-a", "reach-b"):
        s = services[name]
        cmd = s["command"]
        sid = cmd[cmd.index("--server-id") + 1]
        url = cmd[cmd.index("--public-url") + 1]
        assert s["environment"]["REACH_DB"] == "postgresql://reach:secret@postgres:5432/reach", s["environment"]
        assert url in s["environment"]["REACH_ALLOWED_ORIGINS"].split(","), (url, s["environment"])
        assert any(name + "-var" in str(v) for v in s["volumes"]), "%s has no var volume of its own: %s" % (name, s["volumes"])
        seen[sid] = url
    assert len(seen) == 2, "the two stations share a server id: %s" % seen
    ports = [str(p) for p in services["cluster-proxy"]["ports"]]
    with open(os.path.join(repo, "deploy", "nginx-cluster.conf")) as f:
        conf = f.read()
    routes = dict(re.findall(r"listen (\d+) ssl;.*?proxy_pass http://([\w-]+):8080;", conf, re.S))
    for sid, url in seen.items():
        port = url.rsplit(":", 1)[1]
        assert any(port in p for p in ports), "the proxy does not publish %s: %s" % (port, ports)
        station = "reach-a" if sid == "station-a" else "reach-b"
        assert routes.get(port) == station, "port %s goes to %s, not %s" % (port, routes.get(port), station)
    print("cluster profile: %s" % seen)
    print("PASS")


if __name__ == "__main__":
    main(sys.argv[1])
