/* test_deploy.c — the systemd side of deployment: the shipped units pass `systemd-analyze verify` and a
 * hardening threshold, stay in step with each other and with the Dockerfile, and the daemon speaks the
 * notify protocol (READY=1, WATCHDOG=1 while its HTTP side answers, STOPPING=1) on a datagram socket. */
#include <arpa/inet.h>
#include <netinet/in.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>
#include <cjson/cJSON.h>
#include "daemon.h"
#include "deploy_util.h"
#include "harness.h"

/* The deployment tests need no solves: no background map on first start. */
static const char *const quiet_daemon[] = {"--no-precompute", "--no-finer-precompute", NULL};
#include "notify.h"

/* The [Service] lines between the hardening markers, or NULL. */
static char *hardening_block(const char *unit)
{
    const char *a = strstr(unit, "# --- hardening"), *b = strstr(unit, "# --- end of hardening ---");
    if (!a || !b || b < a) return NULL;
    a = strchr(a, '\n');
    if (!a || a > b) return NULL;
    size_t n = (size_t)(b - a);
    char *s = malloc(n + 1);
    if (!s) return NULL;
    memcpy(s, a, n);
    s[n] = '\0';
    return s;
}

/* 1 when the unit holds the directive line "key=value" exactly, at the start of a line. */
static int has_line(const char *unit, const char *line)
{
    size_t n = strlen(line);
    for (const char *p = unit; (p = strstr(p, line)) != NULL; p += n)
        if ((p == unit || p[-1] == '\n') && (p[n] == '\n' || p[n] == '\0')) return 1;
    return 0;
}

/* Copy the unit into dir under name with the installed binary path pointing at the built one, run
 * systemd-analyze verify on it. Returns its exit status; *out gets its output. */
static int verify_unit(const char *unit_text, const char *dir, const char *name, const char *extra, char **out)
{
    char bin[4096], path[4400], cmd[9000];
    pd_test_bin("polydepd", bin, sizeof bin);
    char *abs = realpath(bin, NULL);
    char *text = strdup(unit_text);
    int n = 0;
    text = text ? pd_replace_all(text, "/usr/local/bin/polydepd", abs ? abs : bin, &n) : NULL;
    free(abs);
    if (!text || n < 1) {
        free(text);
        *out = strdup("unit has no ExecStart=/usr/local/bin/polydepd");
        return -1;
    }
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "w");
    if (!f) {
        free(text);
        *out = strdup("cannot write the unit copy");
        return -1;
    }
    fputs(text, f);
    if (extra) fputs(extra, f);
    fclose(f);
    free(text);
    snprintf(cmd, sizeof cmd, "systemd-analyze verify --man=no '%s'", path);
    return pd_run_capture(cmd, out);
}

PD_TEST(api_deploy, systemd_units_verify_and_are_hardened)
{
    char p1[4096], p2[4096], pd[4096], dir[] = "/tmp/pd-test-XXXXXX";
    char *out = NULL;
    PD_EXPECT(pd_run_capture("command -v systemd-analyze", &out) == 0,
              "systemd-analyze is not installed (make deps installs systemd)");
    free(out);
    PD_EXPECT(mkdtemp(dir) != NULL, "mkdtemp failed");

    /* Can systemd-analyze run at all in this container? A minimal correct unit must verify silently. */
    char probe[600];
    snprintf(probe, sizeof probe, "%s/probe.service", dir);
    PD_EXPECT(pd_write_file(probe, "[Service]\nType=simple\nExecStart=/bin/true\n") == 0, "write probe");
    char cmd[1200];
    snprintf(cmd, sizeof cmd, "systemd-analyze verify --man=no '%s'", probe);
    int rc = pd_run_capture(cmd, &out);
    PD_EXPECT(rc == 0 && out && !out[0], "systemd-analyze cannot run here (exit %d: %s) - the unit check was NOT done",
              rc, out ? out : "");
    free(out);

    char *unit = pd_read_file(pd_src_path("deploy/polydepd.service", p1, sizeof p1));
    char *tmpl = pd_read_file(pd_src_path("deploy/polydepd@.service", p2, sizeof p2));
    char *docker = pd_read_file(pd_src_path("deploy/Dockerfile", pd, sizeof pd));
    PD_EXPECT(unit && tmpl && docker, "missing deploy/polydepd.service, polydepd@.service or Dockerfile");

    /* The shipped unit and an instance of the template verify with no output at all (warnings fail). */
    rc = verify_unit(unit, dir, "polydepd.service", NULL, &out);
    PD_EXPECT(rc == 0 && out && !out[0], "verify polydepd.service: exit %d: %s", rc, out ? out : "");
    free(out);
    rc = verify_unit(tmpl, dir, "polydepd@8081.service", NULL, &out);
    PD_EXPECT(rc == 0 && out && !out[0], "verify polydepd@8081.service: exit %d: %s", rc, out ? out : "");
    free(out);
    /* Control: the same check catches a misspelt directive, so the silence above means something. */
    rc = verify_unit(unit, dir, "broken.service", "[Service]\nProtectSystm=strict\n", &out);
    PD_EXPECT(out && strstr(out, "ProtectSystm"), "a unit with a misspelt key verified silently: %s", out ? out : "");
    free(out);

    /* What the issue asks for, line by line. */
    static const char *const required[] = {
        "Type=notify",
        "WatchdogSec=30s",
        "Restart=on-failure",
        "DynamicUser=yes",
        "StateDirectory=polydep",
        "ProtectSystem=strict",
        "NoNewPrivileges=yes",
        "ProtectHome=yes",
        "PrivateTmp=yes",
        "CapabilityBoundingSet=",
        "SystemCallFilter=@system-service",
    };
    for (size_t i = 0; i < sizeof required / sizeof required[0]; i++)
        PD_EXPECT(has_line(unit, required[i]), "polydepd.service lacks '%s'", required[i]);
    PD_EXPECT(has_line(unit, "ExecStart=/usr/local/bin/polydepd --listen 127.0.0.1:8080 --db "
                             "/var/lib/polydep/polydep.db"),
              "polydepd.service ExecStart changed; keep the Dockerfile and docs/deploy.md in step");
    /* ~@process would forbid clone(), i.e. pthread_create (systemd.exec(5), SystemCallFilter=). */
    for (const char *l = unit; (l = strstr(l, "\nSystemCallFilter=")) != NULL; l++) {
        const char *eol = strchr(l + 1, '\n'), *hit = strstr(l, "@process");
        PD_EXPECT(!hit || (eol && hit > eol), "a SystemCallFilter= line names @process");
    }

    /* Both units carry the same hardening block. */
    char *h1 = hardening_block(unit), *h2 = hardening_block(tmpl);
    PD_EXPECT(h1 && h2, "hardening markers missing in one of the units");
    int same = strcmp(h1, h2) == 0;
    free(h1);
    free(h2);
    PD_EXPECT(same, "the hardening blocks of polydepd.service and polydepd@.service differ");

    /* The container runs the same binary path on the same database path, as a non-root user. */
    PD_EXPECT(strstr(docker, "/usr/local/bin/polydepd") && strstr(docker, "/var/lib/polydep/polydep.db") &&
                  strstr(docker, "VOLUME [\"/var/lib/polydep\"]") && strstr(docker, "\nUSER "),
              "Dockerfile is out of step with the unit (binary, database path, volume, USER)");

    /* systemd's own exposure score (0 safe .. 10 unsafe) must stay under 2.0. */
    char sec[5000];
    snprintf(sec, sizeof sec, "cd '%s' && systemd-analyze security --offline=yes --threshold=20 polydepd.service", dir);
    rc = pd_run_capture(sec, &out);
    const char *score = out ? strstr(out, "Overall exposure level") : NULL;
    PD_EXPECT(rc == 0 && score, "systemd-analyze security: exit %d: %.400s", rc, score ? score : "");
    char line[160];
    sscanf(score, "%159[^\n]", line);
    pd_test_note(t, "%s", line);
    free(out);

    free(unit);
    free(tmpl);
    free(docker);
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    if (system(cmd) != 0) pd_test_note(t, "cleanup of %s failed", dir);
}

/* A datagram socket bound at a fresh path; fd or -1. */
static int bind_notify_socket(const char *path)
{
    struct sockaddr_un sa;
    memset(&sa, 0, sizeof sa);
    sa.sun_family = AF_UNIX;
    if (strlen(path) >= sizeof sa.sun_path) return -1;
    strcpy(sa.sun_path, path);
    int fd = socket(AF_UNIX, SOCK_DGRAM, 0);
    if (fd < 0) return -1;
    if (bind(fd, (struct sockaddr *)&sa, sizeof sa) != 0) {
        close(fd);
        return -1;
    }
    return fd;
}

static void notify_sequence(pd_test_ctx *t, pd_test_daemon *d, int fd)
{
    char buf[512];

    /* READY=1 comes (the daemon answered /healthz already, so it was sent after listening). */
    int ready = 0, pings = 0, other = 0;
    long long t0 = pd_now_ms();
    while (!ready && pd_now_ms() - t0 < 5000) {
        if (pd_recv_timeout(fd, buf, sizeof buf, 200) < 0) continue;
        if (strncmp(buf, "READY=1", 7) == 0)
            ready = 1;
        else if (strcmp(buf, "WATCHDOG=1") == 0)
            pings++;
        else
            other++;
    }
    PD_EXPECT(ready, "no READY=1 on NOTIFY_SOCKET within 5 s");

    /* One second of watchdog: about 10 pings nominally; at least 4 even on a loaded sanitizer run. */
    pings = 0;
    t0 = pd_now_ms();
    while (pd_now_ms() - t0 < 1000) {
        if (pd_recv_timeout(fd, buf, sizeof buf, 100) < 0) continue;
        if (strcmp(buf, "WATCHDOG=1") == 0)
            pings++;
        else
            other++;
    }
    pd_test_note(t, "WATCHDOG=1 pings in 1.0 s with WATCHDOG_USEC=200000: %d (nominal 10)", pings);
    PD_EXPECT(pings >= 4 && pings <= 13, "expected 4..13 WATCHDOG=1 in 1 s at a 100 ms period, got %d", pings);
    PD_EXPECT_INT(other, 0, "unexpected notify messages");

    PD_EXPECT_INT(pd_daemon_stop(d, 0), 0, "exit status after SIGTERM");
    int stopping = 0;
    while (pd_recv_timeout(fd, buf, sizeof buf, 200) >= 0)
        if (strcmp(buf, "STOPPING=1") == 0) stopping = 1;
    PD_EXPECT(stopping, "no STOPPING=1 after SIGTERM");
}

PD_TEST(api_deploy, notify_ready_watchdog_stopping)
{
    char dir[] = "/tmp/pd-test-XXXXXX", sock[128];
    PD_EXPECT(mkdtemp(dir) != NULL, "mkdtemp failed");
    snprintf(sock, sizeof sock, "%s/notify.sock", dir);
    int fd = bind_notify_socket(sock);
    PD_EXPECT(fd >= 0, "cannot bind a datagram socket at %s", sock);

    /* As systemd would start it with WatchdogSec=0.2s: pings expected every 100 ms. */
    setenv("NOTIFY_SOCKET", sock, 1);
    setenv("WATCHDOG_USEC", "200000", 1);
    unsetenv("WATCHDOG_PID");
    pd_test_daemon d;
    int started = pd_daemon_start(&d, 0, quiet_daemon);
    unsetenv("NOTIFY_SOCKET");
    unsetenv("WATCHDOG_USEC");
    if (started == 0)
        notify_sequence(t, &d, fd);
    else
        pd_test_fail(t, __FILE__, __LINE__, "polydepd did not start (log in /tmp/pd-test-*)");
    pd_daemon_stop(&d, 0);
    pd_daemon_cleanup(&d);
    close(fd);
    unlink(sock);
    rmdir(dir);
}

/* The watchdog must not ping for a daemon whose HTTP side does not answer: a listener that accepts
 * connections (kernel backlog) but never replies, and a closed port. A real daemon is the control. */
PD_TEST(api_deploy, watchdog_pings_only_while_healthz_answers)
{
    char dir[] = "/tmp/pd-test-XXXXXX", sock[128], buf[256];
    pd_error err = {{0}};
    PD_EXPECT(mkdtemp(dir) != NULL, "mkdtemp failed");
    snprintf(sock, sizeof sock, "%s/notify.sock", dir);
    int fd = bind_notify_socket(sock);
    PD_EXPECT(fd >= 0, "cannot bind %s", sock);

    int mute = socket(AF_INET, SOCK_STREAM, 0);
    struct sockaddr_in sa;
    memset(&sa, 0, sizeof sa);
    sa.sin_family = AF_INET;
    sa.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t sl = sizeof sa;
    PD_EXPECT(mute >= 0 && bind(mute, (struct sockaddr *)&sa, sizeof sa) == 0 && listen(mute, 16) == 0 &&
                  getsockname(mute, (struct sockaddr *)&sa, &sl) == 0,
              "cannot open the mute listener");
    int mute_port = ntohs(sa.sin_port);

    PD_EXPECT(pd_watchdog_probe("127.0.0.1", mute_port, 200, &err) == PD_EIO, "probe of a mute port passed");
    PD_EXPECT(strstr(err.msg, "status line") != NULL, "mute port error: %s", err.msg);
    int closed = pd_free_port();
    PD_EXPECT(pd_watchdog_probe("127.0.0.1", closed, 200, &err) == PD_EIO, "probe of a closed port passed");

    pd_watchdog *wd = NULL;
    PD_EXPECT(pd_watchdog_start(sock, 100000, "127.0.0.1", mute_port, &wd, &err) == PD_OK, "%s", err.msg);
    int got = 0;
    long long t0 = pd_now_ms();
    while (pd_now_ms() - t0 < 600)
        if (pd_recv_timeout(fd, buf, sizeof buf, 50) >= 0) got++;
    long sent = pd_watchdog_pings(wd);
    pd_watchdog_stop(wd);
    PD_EXPECT_INT(got, 0, "datagrams while the probe fails");
    PD_EXPECT_INT(sent, 0, "pings counted while the probe fails");
    close(mute);

    /* Control: against a live daemon the same pinger pings, from the first period on. */
    pd_test_daemon d;
    PD_EXPECT(pd_daemon_start(&d, 0, quiet_daemon) == 0, "polydepd did not start");
    pd_status probe_rc = pd_watchdog_probe("0.0.0.0", d.port, 2000, &err);
    pd_status start_rc = probe_rc ? probe_rc : pd_watchdog_start(sock, 100000, "127.0.0.1", d.port, &wd, &err);
    t0 = pd_now_ms();
    while (!start_rc && pd_now_ms() - t0 < 600)
        if (pd_recv_timeout(fd, buf, sizeof buf, 50) >= 0 && strcmp(buf, "WATCHDOG=1") == 0) got++;
    pd_watchdog_stop(wd);
    pd_daemon_stop(&d, 0);
    pd_daemon_cleanup(&d);
    PD_EXPECT(probe_rc == PD_OK && start_rc == PD_OK, "probe of / watchdog on a live daemon: %s", err.msg);
    pd_test_note(t, "pings in 0.6 s at a 50 ms period against a live daemon: %d", got);
    PD_EXPECT(got >= 3, "expected >= 3 pings against a live daemon in 0.6 s, got %d", got);

    /* The environment gate: WATCHDOG_PID naming another process means no watchdog here. */
    setenv("NOTIFY_SOCKET", sock, 1);
    setenv("WATCHDOG_USEC", "100000", 1);
    setenv("WATCHDOG_PID", "1", 1);
    pd_status rc = pd_watchdog_start_from_env("127.0.0.1", 1, &wd, &err);
    unsetenv("WATCHDOG_PID");
    unsetenv("WATCHDOG_USEC");
    unsetenv("NOTIFY_SOCKET");
    PD_EXPECT(rc == PD_OK && wd == NULL, "a watchdog started for WATCHDOG_PID=1");
    close(fd);
    unlink(sock);
    rmdir(dir);
}

/* The abstract namespace form of NOTIFY_SOCKET ("@name") works too, and bad addresses are refused. */
PD_TEST(api_deploy, notify_abstract_socket_and_bad_address)
{
    char name[64], buf[64];
    pd_error err = {{0}};
    snprintf(name, sizeof name, "@pd-test-notify-%ld", (long)getpid());
    struct sockaddr_un sa;
    memset(&sa, 0, sizeof sa);
    sa.sun_family = AF_UNIX;
    memcpy(sa.sun_path + 1, name + 1, strlen(name) - 1);
    int fd = socket(AF_UNIX, SOCK_DGRAM, 0);
    PD_EXPECT(fd >= 0 && bind(fd, (struct sockaddr *)&sa,
                              (socklen_t)(offsetof(struct sockaddr_un, sun_path) + strlen(name))) == 0,
              "cannot bind abstract socket %s", name);
    PD_EXPECT(pd_notify_to(name, "READY=1", &err) == PD_OK, "%s", err.msg);
    PD_EXPECT(pd_recv_timeout(fd, buf, sizeof buf, 1000) == 7 && strcmp(buf, "READY=1") == 0,
              "abstract socket got '%s'", buf);
    close(fd);
    PD_EXPECT(pd_notify_to("relative/path", "READY=1", &err) == PD_EINVAL, "a relative NOTIFY_SOCKET was used");
    PD_EXPECT(pd_notify_to("/nonexistent/dir/sock", "READY=1", &err) == PD_EIO, "send to nowhere succeeded");
    unsetenv("NOTIFY_SOCKET");
    PD_EXPECT(pd_notify("READY=1", &err) == PD_OK, "pd_notify without NOTIFY_SOCKET must be a no-op");
}

/* The Kubernetes and Slurm manifests (no cluster here) agree with each other and with the Dockerfile:
 * tests/deploy/check_manifests.py parses them and lists the polydep commands they would run. */
PD_TEST(api_deploy, cluster_manifests_agree)
{
    char root[4096], cmd[8400];
    pd_src_path("deploy", root, sizeof root); /* "deploy" or "<build>/../deploy" */
    root[strlen(root) - strlen("deploy")] = '\0';
    if (!root[0]) snprintf(root, sizeof root, ".");
    snprintf(cmd, sizeof cmd, "/usr/bin/python3 '%s/tests/deploy/check_manifests.py' '%s'", root, root);
    char *out = NULL;
    int rc = pd_run_capture(cmd, &out);
    cJSON *j = out ? cJSON_Parse(out) : NULL;
    const cJSON *errors = cJSON_GetObjectItem(j, "errors"), *cmds = cJSON_GetObjectItem(j, "commands");
    int ok = rc == 0 && cJSON_IsArray(errors) && cJSON_GetArraySize(errors) == 0 && cJSON_IsArray(cmds);
    if (!ok) {
        pd_test_fail(t, __FILE__, __LINE__, "check_manifests.py (exit %d): %.600s", rc, out ? out : "");
        cJSON_Delete(j);
        free(out);
        return;
    }
    free(out);
    /* Run what the manifests would run: map with --dry-run (the shard's size), merge against shards that
     * do not exist here (its arguments must parse: exit 1 "cannot read shard", not 2 "usage"). */
    int maps = 0, merges = 0;
    const cJSON *c;
    char bin[1024], dir[] = "/tmp/pd-test-XXXXXX", into[256] = "";
    pd_test_bin("polydep", bin, sizeof bin);
    PD_EXPECT(mkdtemp(dir) != NULL, "mkdtemp");
    cJSON_ArrayForEach(c, cmds)
    {
        const char *verb = cJSON_GetStringValue(cJSON_GetArrayItem(c, 0));
        size_t len = (size_t)snprintf(cmd, sizeof cmd, "'%s'", bin);
        const cJSON *arg;
        cJSON_ArrayForEach(arg, c)
        {
            /* Every file of the manifests (/maps/..., /work/...) moves into a scratch folder here. */
            const char *a = cJSON_GetStringValue(arg);
            const char *slash = a ? strrchr(a, '/') : NULL;
            char moved[256];
            if (a && slash && strstr(a, ".db")) {
                snprintf(moved, sizeof moved, "%s%s", dir, slash);
                a = moved;
                if (!strchr(moved, '*')) snprintf(into, sizeof into, "%s", moved);
            }
            if (a && len < sizeof cmd) len += (size_t)snprintf(cmd + len, sizeof cmd - len, " '%s'", a);
        }
        int is_map = verb && strcmp(verb, "map") == 0;
        if (len < sizeof cmd) snprintf(cmd + len, sizeof cmd - len, "%s", is_map ? " --dry-run" : "");
        rc = pd_run_capture(cmd, &out);
        long idx = -1, n = 0, mine = 0, total = 0;
        if (is_map && out && sscanf(out, "shard %ld/%ld: %ld of %ld points", &idx, &n, &mine, &total) == 4 && rc == 0 &&
            idx == 0 && n > 0 && mine == (total + n - 1) / n)
            maps++;
        else if (!is_map && out && rc == 1 && strstr(out, "cannot read shard") && access(into, F_OK) != 0)
            merges++;
        else
            pd_test_fail(t, __FILE__, __LINE__, "manifest command %s: exit %d: %.300s", cmd, rc, out ? out : "");
        free(out);
    }
    cJSON_Delete(j);
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    if (system(cmd) != 0) pd_test_note(t, "cleanup of %s failed", dir);
    PD_EXPECT(maps == 2 && merges == 2,
              "expected a map and a merge command from k8s and from Slurm (a refused merge creating no file), "
              "got %d, %d",
              maps, merges);
}

/* deploy/Dockerfile cannot be built here; tests/deploy/check_dockerfile.sh checks its package lists
 * against this Debian 12: the -dev packages of tests/deps.sh in the build stage, and the runtime stage
 * providing every shared library the built binaries load. */
PD_TEST(api_deploy, dockerfile_packages_cover_the_binaries)
{
    char root[1024], bin[1024], cmd[3 * 1024 + 64];
    pd_src_path("deploy", root, sizeof root);
    root[strlen(root) - strlen("deploy")] = '\0';
    if (!root[0]) snprintf(root, sizeof root, ".");
    pd_test_bin(".", bin, sizeof bin);
    snprintf(cmd, sizeof cmd, "sh '%s/tests/deploy/check_dockerfile.sh' '%s' '%s'", root, root, bin);
    char *out = NULL;
    int rc = pd_run_capture(cmd, &out);
    int ok = rc == 0 && out && strncmp(out, "ok: ", 4) == 0;
    if (ok) pd_test_note(t, "%.*s", (int)strcspn(out, "\n"), out);
    if (!ok) pd_test_fail(t, __FILE__, __LINE__, "check_dockerfile.sh (exit %d): %.600s", rc, out ? out : "");
    free(out);
}
