/*
 * The robot's side of randpol's transport test on the robot's own Cyclone
 * DDS version (0.10.2, Debian's libddsc0debian), in C as Unitree's SDK
 * uses it. It behaves as scripts/dds/peer.py does, with the same flags and
 * the same JSON lines on stdout, so crates/randpol-dds/tests/cyclone_peer.rs
 * runs one test body against both:
 *
 *   - publishes LowState_ on rt/lowstate every --period-ms (bandwidth 9088,
 *     tick counting up, Unitree's CRC over the C struct);
 *   - takes LowCmd_ from rt/lowcmd, checks each one's CRC and echoes the
 *     first motor's q and kp into motor_state[0].q and .dq;
 *   - stops after --commands commands or --seconds, printing a summary.
 *
 * Built by scripts/setup-cyclonedds-c.sh with idlc's code for
 * unitree_go.idl.
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "dds/dds.h"
#include "dds/version.h"
#include "unitree_go.h"

typedef unitree_go_msg_dds__LowState_ LowState;
typedef unitree_go_msg_dds__LowCmd_ LowCmd;

/* Unitree's checksum: CRC-32 with polynomial 0x04C11DB7, initial value
 * 0xFFFFFFFF, no reflection and no final xor, fed the 32-bit words of the
 * message's C struct (little-endian words, most significant bit first),
 * all but the last word, which holds the CRC itself. */
static uint32_t unitree_crc(const void *msg, size_t size)
{
    const uint32_t poly = 0x04C11DB7u;
    uint32_t crc = 0xFFFFFFFFu;
    size_t words = size / 4 - 1;
    for (size_t i = 0; i < words; i++) {
        uint32_t word;
        memcpy(&word, (const uint8_t *)msg + 4 * i, 4);
        for (int bit = 31; bit >= 0; bit--) {
            uint32_t top = crc & 0x80000000u;
            crc <<= 1;
            if (top)
                crc ^= poly;
            if ((word >> bit) & 1u)
                crc ^= poly;
        }
    }
    return crc;
}

static double now_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static void usage(void)
{
    fprintf(stderr, "usage: peer --domain N [--interface lo] [--commands 50] "
                    "[--seconds 20] [--period-ms 10]\n");
    exit(2);
}

int main(int argc, char **argv)
{
    int domain = -1;
    const char *iface = "lo";
    long commands = 50;
    double seconds = 20.0, period_ms = 10.0;
    for (int i = 1; i < argc; i++) {
        if (i + 1 >= argc)
            usage();
        if (!strcmp(argv[i], "--domain"))
            domain = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--interface"))
            iface = argv[++i];
        else if (!strcmp(argv[i], "--commands"))
            commands = atol(argv[++i]);
        else if (!strcmp(argv[i], "--seconds"))
            seconds = atof(argv[++i]);
        else if (!strcmp(argv[i], "--period-ms"))
            period_ms = atof(argv[++i]);
        else
            usage();
    }
    if (domain < 0)
        usage();

    /* One interface, as the SDK pins its NIC. */
    char uri[256];
    snprintf(uri, sizeof uri,
             "<CycloneDDS><Domain Id='any'><General><Interfaces>"
             "<NetworkInterface name='%s'/></Interfaces></General></Domain></CycloneDDS>",
             iface);
    setenv("CYCLONEDDS_URI", uri, 1);

    dds_entity_t dp = dds_create_participant((dds_domainid_t)domain, NULL, NULL);
    if (dp < 0) {
        fprintf(stderr, "dds_create_participant: %s\n", dds_strretcode(-dp));
        return 1;
    }
    dds_entity_t state_topic =
        dds_create_topic(dp, &unitree_go_msg_dds__LowState__desc, "rt/lowstate", NULL, NULL);
    dds_entity_t cmd_topic =
        dds_create_topic(dp, &unitree_go_msg_dds__LowCmd__desc, "rt/lowcmd", NULL, NULL);
    dds_entity_t writer = dds_create_writer(dp, state_topic, NULL, NULL);
    dds_entity_t reader = dds_create_reader(dp, cmd_topic, NULL, NULL);
    if (state_topic < 0 || cmd_topic < 0 || writer < 0 || reader < 0) {
        fprintf(stderr, "creating topics, writer or reader failed\n");
        return 1;
    }
    printf("{\"event\": \"ready\", \"domain\": %d, \"interface\": \"%s\", "
           "\"cyclonedds\": \"%s\"}\n",
           domain, iface, DDS_VERSION);
    fflush(stdout);

    LowState state;
    memset(&state, 0, sizeof state);
    state.head[0] = 0xFE;
    state.head[1] = 0xEF;
    state.bandwidth = 9088;
    state.imu_state.quaternion[0] = 1.0f;

    enum { BATCH = 64 };
    static LowCmd cmds[BATCH];
    void *samples[BATCH];
    dds_sample_info_t infos[BATCH];
    for (int i = 0; i < BATCH; i++)
        samples[i] = &cmds[i];

    long received = 0, crc_ok = 0, crc_bad = 0;
    double start = now_s(), next_state = start;
    while (received < commands && now_s() - start < seconds) {
        int n = dds_take(reader, samples, infos, BATCH, BATCH);
        for (int i = 0; i < n; i++) {
            if (!infos[i].valid_data)
                continue;
            const LowCmd *c = &cmds[i];
            received++;
            if (unitree_crc(c, sizeof *c) == c->crc) {
                crc_ok++;
                state.motor_state[0].q = c->motor_cmd[0].q;
                state.motor_state[0].dq = c->motor_cmd[0].kp;
            } else {
                crc_bad++;
            }
            if (received == 1) {
                printf("{\"event\": \"first_lowcmd\", \"q0\": %g, \"kp0\": %g, "
                       "\"level_flag\": %u, \"crc_ok\": %s}\n",
                       c->motor_cmd[0].q, c->motor_cmd[0].kp, c->level_flag,
                       crc_bad == 0 ? "true" : "false");
                fflush(stdout);
            }
        }
        double t = now_s();
        if (t >= next_state) {
            state.tick++;
            state.crc = unitree_crc(&state, sizeof state);
            dds_write(writer, &state);
            next_state = t + period_ms / 1000.0;
        }
        dds_sleepfor(DDS_USECS(500));
    }
    printf("{\"event\": \"done\", \"received\": %ld, \"crc_ok\": %ld, \"crc_bad\": %ld, "
           "\"seconds\": %.3f, \"sizeof_lowstate\": %zu, \"sizeof_lowcmd\": %zu}\n",
           received, crc_ok, crc_bad, now_s() - start, sizeof(LowState), sizeof(LowCmd));
    fflush(stdout);
    dds_delete(dp);
    return received >= commands && crc_bad == 0 ? 0 : 1;
}
