"""The controller side of the simulated hardware in the loop: a POSIX UDP server around the
generated module, speaking the frame format of :mod:`biped_zmp.embedded.frames`.

:data:`SERVER_SOURCE` is the server (C99 with POSIX sockets, independent of the controller);
:func:`build_server` compiles it with a generated module into an executable.  One sensor
frame in, one command frame out; a gap in the sequence numbers (a dropped frame) is caught up
by stepping the controller once per missing sample on the last inputs, so that its clock
stays on the plant's.
"""

from __future__ import annotations

from pathlib import Path

from biped_zmp.embedded.build import C_FLAGS, compiler, run_compiler
from biped_zmp.embedded.codegen import GeneratedModule, write_module
from biped_zmp.embedded.frames import (
    COMMAND_MAGIC,
    KIND_RESET,
    KIND_STEP,
    KIND_STOP,
    SENSOR_MAGIC,
    STATUS_CAUGHT_UP,
    STATUS_NO_CONTACT,
)

__all__ = ["SERVER_SOURCE", "build_server"]

SERVER_SOURCE = r"""/* bzc_udp_server.c: the generated controller behind a UDP socket (frames: README.md). */
#define _POSIX_C_SOURCE 200112L
#include <arpa/inet.h>
#include <netinet/in.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/types.h>

#include "biped_zmp_controller.h"

#define SENSOR_MAGIC @SENSOR_MAGIC@u
#define COMMAND_MAGIC @COMMAND_MAGIC@u
#define KIND_STEP @KIND_STEP@u
#define KIND_RESET @KIND_RESET@u
#define KIND_STOP @KIND_STOP@u
#define STATUS_CAUGHT_UP @STATUS_CAUGHT_UP@u
#define STATUS_NO_CONTACT @STATUS_NO_CONTACT@u
#define SENSOR_BYTES (16 + 11 * 8)
#define COMMAND_BYTES (16 + 10 * 8)

/* Little-endian wire format on a little-endian host (x86-64, ARM): memcpy in and out. */
static uint32_t get_u32(const unsigned char *b) { uint32_t v; memcpy(&v, b, 4); return v; }
static double get_f64(const unsigned char *b) { double v; memcpy(&v, b, 8); return v; }
static void put_u32(unsigned char *b, uint32_t v) { memcpy(b, &v, 4); }
static void put_f64(unsigned char *b, double v) { memcpy(b, &v, 8); }

static void read_inputs(const unsigned char *b, bzc_inputs *in)
{
    const unsigned char *d = b + 16 + 8; /* after the header and t_s */
    in->cell_force_N[0] = (bzc_real)get_f64(d + 0);
    in->cell_force_N[1] = (bzc_real)get_f64(d + 8);
    in->motor_rad[0] = (bzc_real)get_f64(d + 16);
    in->motor_rad[1] = (bzc_real)get_f64(d + 24);
    in->motor_rad_per_s[0] = (bzc_real)get_f64(d + 32);
    in->motor_rad_per_s[1] = (bzc_real)get_f64(d + 40);
    in->ankle_reference[0] = (bzc_real)get_f64(d + 48);
    in->ankle_reference[1] = (bzc_real)get_f64(d + 56);
    in->ankle_reference[2] = (bzc_real)get_f64(d + 64);
    in->zmp_reference = (bzc_real)get_f64(d + 72);
}

static void write_command(unsigned char *b, uint32_t seq, uint32_t status, const bzc_outputs *o)
{
    unsigned char *d = b + 16;
    put_u32(b, COMMAND_MAGIC);
    put_u32(b + 4, seq);
    put_u32(b + 8, status);
    put_u32(b + 12, (uint32_t)o->active_region);
    put_f64(d + 0, (double)o->motor_voltage_V[0]);
    put_f64(d + 8, (double)o->motor_voltage_V[1]);
    put_f64(d + 16, (double)o->sliding_variables[0]);
    put_f64(d + 24, (double)o->sliding_variables[1]);
    put_f64(d + 32, (double)o->trunk_reference[0]);
    put_f64(d + 40, (double)o->trunk_reference[1]);
    put_f64(d + 48, (double)o->trunk_reference[2]);
    put_f64(d + 56, (double)o->zmp);
    put_f64(d + 64, (double)o->zmp_error);
    put_f64(d + 72, (double)o->contact_valid);
}

int main(int argc, char **argv)
{
    int fd, port;
    struct sockaddr_in addr, peer;
    socklen_t peer_len;
    unsigned char buf[256], reply[COMMAND_BYTES];
    bzc_state state;
    bzc_inputs in, last;
    bzc_outputs out;
    uint32_t expected = 0, caught_up = 0;
    int have_last = 0;

    if (argc != 2) {
        fprintf(stderr, "usage: %s PORT\n", argv[0]);
        return 2;
    }
    port = atoi(argv[1]);
    fd = socket(AF_INET, SOCK_DGRAM, 0);
    if (fd < 0) { perror("socket"); return 1; }
    memset(&addr, 0, sizeof addr);
    addr.sin_family = AF_INET;
    addr.sin_port = htons((unsigned short)port);
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (bind(fd, (struct sockaddr *)&addr, sizeof addr) != 0) { perror("bind"); return 1; }
    bzc_init(&state);
    memset(&last, 0, sizeof last);
    for (;;) {
        uint32_t kind, seq, status = 0;
        ssize_t n;
        peer_len = sizeof peer;
        n = recvfrom(fd, buf, sizeof buf, 0, (struct sockaddr *)&peer, &peer_len);
        if (n != SENSOR_BYTES || get_u32(buf) != SENSOR_MAGIC) continue; /* not ours */
        kind = get_u32(buf + 4);
        seq = get_u32(buf + 8);
        if (kind == KIND_STOP) break;
        read_inputs(buf, &in);
        if (kind == KIND_RESET) {
            /* motor_rad[1] carries the trunk set point, cell_force_N the cells at rest. */
            bzc_reset(&state, in.motor_rad[1], in.cell_force_N);
            expected = 0; /* the next step is sample 0 */
            have_last = 0;
            memset(&out, 0, sizeof out);
        } else if (kind == KIND_STEP) {
            if (seq < expected) continue; /* a stale duplicate */
            /* A dropped frame: step on the last inputs once per missing sample. */
            while (have_last && expected < seq) {
                bzc_step(&state, &last, &out);
                ++expected;
                ++caught_up;
                status |= STATUS_CAUGHT_UP;
            }
            bzc_step(&state, &in, &out);
            last = in;
            have_last = 1;
            expected = seq + 1;
            if (out.contact_valid < 0.5) status |= STATUS_NO_CONTACT;
        } else {
            continue;
        }
        write_command(reply, seq, status, &out);
        sendto(fd, reply, sizeof reply, 0, (struct sockaddr *)&peer, peer_len);
    }
    fprintf(stdout, "caught_up %u\n", (unsigned)caught_up);
    return 0;
}
"""


def _source() -> str:
    text = SERVER_SOURCE
    for name, value in (
        ("SENSOR_MAGIC", SENSOR_MAGIC),
        ("COMMAND_MAGIC", COMMAND_MAGIC),
        ("KIND_STEP", KIND_STEP),
        ("KIND_RESET", KIND_RESET),
        ("KIND_STOP", KIND_STOP),
        ("STATUS_CAUGHT_UP", STATUS_CAUGHT_UP),
        ("STATUS_NO_CONTACT", STATUS_NO_CONTACT),
    ):
        text = text.replace(f"@{name}@", str(int(value)))
    return text


def build_server(module: GeneratedModule, build_dir) -> Path:
    """Write ``module`` and the server into ``build_dir``; compile ``bzc_udp_server``."""
    build = Path(build_dir)
    write_module(module, build)
    src = build / "bzc_udp_server.c"
    src.write_text(_source())
    exe = build / "bzc_udp_server"
    run_compiler([compiler("cc"), *C_FLAGS, "-O2", str(src), str(build / "biped_zmp_controller.c"),
          "-o", str(exe), "-lm"])  # fmt: skip
    return exe
