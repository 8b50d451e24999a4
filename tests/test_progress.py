"""biped_zmp.util.progress: plain lines off a terminal, a throttled bar with an ETA on one."""

import io

from biped_zmp.pipeline.reproduce import report_line
from biped_zmp.util.progress import Progress, format_duration


class FakeTTY(io.StringIO):
    def isatty(self):
        return True


class Clock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def test_off_a_terminal_each_step_is_its_message_on_one_line():
    out = io.StringIO()
    bar = Progress(3, "identify", out)
    bar.advance(1, "point 1/3")
    bar.advance()  # no message: no line
    bar.note("an extra line")
    bar.advance(1, "point 3/3")
    bar.close()
    assert out.getvalue() == "point 1/3\nan extra line\npoint 3/3\n"
    assert "\r" not in out.getvalue() and bar.done == 3


def test_timestamps_prefix_the_plain_lines_like_reproduce_always_did():
    clock, out = Clock(), io.StringIO()
    bar = Progress(2, "reproduce", out, timestamps=True, clock=clock)
    clock.t += 12.34
    bar.advance(1, "SMART transmission figure (Figs. 1-2)")
    assert out.getvalue() == "[   12.3 s] SMART transmission figure (Figs. 1-2)\n"


def test_quiet_writes_nothing_anywhere():
    for stream in (io.StringIO(), FakeTTY()):
        bar = Progress(2, "x", stream, quiet=True)
        bar.advance(1, "a")
        bar.note("b")
        bar.close()
        assert stream.getvalue() == ""


def test_on_a_terminal_a_bar_with_eta_carriage_returns_and_a_final_newline():
    clock, out = Clock(), FakeTTY()
    bar = Progress(60, "campaign", out, clock=clock)
    clock.t += 80.0
    bar.advance(12, "12/60 runs")
    text = out.getvalue()
    assert text.startswith("\r")
    # 80 s for 12 steps: 48 left at 6.67 s each = 320 s.
    assert text.endswith("campaign [####................] 12/60 ETA 5m20s 12/60 runs")
    bar.close()
    assert out.getvalue().endswith("\n") and out.getvalue().count("\n") == 1


def test_the_bar_redraws_at_most_ten_times_a_second_but_always_at_the_end():
    clock, out = Clock(), FakeTTY()
    bar = Progress(100, "x", out, clock=clock)
    for _ in range(99):
        clock.t += 0.001
        bar.advance()
    assert out.getvalue().count("\r") == 1  # the first step only: 0.1 s not yet passed
    clock.t += 0.001
    bar.advance()
    assert out.getvalue().count("\r") == 2 and "100/100 ETA 0s" in out.getvalue()


def test_notes_go_above_the_bar_and_the_bar_comes_back():
    clock, out = Clock(), FakeTTY()
    bar = Progress(4, "reproduce", out, clock=clock)
    bar.advance(1, "step one")
    bar.note("E1/case/closed: cached")
    lines = out.getvalue().split("\n")
    assert lines[0].endswith("E1/case/closed: cached")
    assert "reproduce [#####...............] 1/4" in lines[1]


def test_skipped_steps_count_in_the_bar_but_not_in_the_rate():
    clock, out = Clock(), FakeTTY()
    bar = Progress(10, "identify", out, clock=clock)
    bar.skip(8)
    assert bar.eta_s() is None and "8/10 ETA --" in bar.bar()
    clock.t += 30.0
    bar.advance(1, "point")
    assert bar.eta_s() == 30.0 and "9/10 ETA 30s point" in out.getvalue()


def test_durations():
    assert [format_duration(s) for s in (0, 45.4, 80, 3599, 7500)] == [
        "0s",
        "45s",
        "1m20s",
        "59m59s",
        "2h05m",
    ]


def test_reproduce_ends_with_where_the_report_is_and_the_verdict_counts():
    claims = [{"verdict": v} for v in ("pass", "fail", "fail", "pass", "fail")]
    assert (
        report_line("out", {"claims": claims})
        == "report: out/report.html (5 claims: 2 pass, 3 fail)"
    )
    assert report_line("out", {}) == "report: out/report.html (0 claims)"
