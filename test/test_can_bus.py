"""The bus layer: bus-off / error-passive detection and recovery with back-off, never a crash."""

import itertools
import uuid

import can
import pytest

from crawler_hw_bridge.bus import (
    CAN_ERR_BUSOFF,
    CAN_ERR_CRTL,
    CAN_ERR_CRTL_ACTIVE,
    CAN_ERR_CRTL_TX_PASSIVE,
    BusHealth,
    CanBus,
)
from crawler_hw_bridge.errors import (
    CanInitError,
    CanOperationError,
    CanTimeoutError,
    CrawlerCanError,
    translate,
)


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


class FlakyBus(can.BusABC):
    """A bus whose sends and receives fail while ``broken`` is True."""

    opened = 0

    def __init__(self, broken: list[bool], state: list[can.BusState] | None = None):
        super().__init__(channel="flaky")
        FlakyBus.opened += 1
        self.broken = broken
        self._state = state
        self.sent: list[can.Message] = []
        self.inbox: list[can.Message] = []

    def send(self, msg, timeout=None):
        if self.broken[0]:
            raise can.CanOperationError("Transmit buffer full")
        self.sent.append(msg)

    def _recv_internal(self, timeout):
        if self.broken[0]:
            raise can.CanOperationError("Network is down")
        return (self.inbox.pop(0) if self.inbox else None), False


class StatefulBus(FlakyBus):
    @property
    def state(self):
        return self._state[0]


def _bus(clock, broken, **kwargs) -> tuple[CanBus, list[FlakyBus]]:
    made: list[FlakyBus] = []

    def opener():
        made.append(FlakyBus(broken))
        return made[-1]

    bus = CanBus(opener, clock, backoff_initial_s=0.1, backoff_max_s=0.8, **kwargs)
    bus.open()
    return bus, made


def test_send_failures_go_bus_off_and_reopen_with_doubling_backoff():
    clock, broken = Clock(), [False]
    bus, made = _bus(clock, broken, error_threshold=3)
    assert bus.send(0x10, b"\x01") and bus.health is BusHealth.ACTIVE
    broken[0] = True
    assert not bus.send(0x10, b"\x01") and not bus.send(0x10, b"\x01")
    assert bus.health is BusHealth.ACTIVE  # two failures: below the threshold
    assert not bus.send(0x10, b"\x01")
    assert bus.health is BusHealth.BUS_OFF and bus.stats.bus_off_events == 1
    assert not bus.send(0x10, b"\x01") and bus.stats.tx_dropped == 1
    reopen_times = []
    while clock.t < 3.0:  # still broken: every re-open fails again at once
        clock.t = round(clock.t + 0.01, 6)
        attempts = bus.stats.reopen_attempts
        bus.service()
        if bus.stats.reopen_attempts > attempts:
            reopen_times.append(clock.t)
            for _ in range(3):
                bus.send(0x10, b"\x01")
    gaps = [b - a for a, b in itertools.pairwise(reopen_times)]
    assert reopen_times[0] == pytest.approx(0.1, abs=0.011)  # the clock ticks in 10 ms
    expected = [0.2, 0.4] + [0.8] * (len(gaps) - 2)  # doubles up to the maximum
    assert gaps == pytest.approx(expected, abs=0.011) and len(gaps) >= 4
    broken[0] = False
    clock.t += 1.0
    bus.service()
    assert bus.health is BusHealth.ACTIVE and bus.send(0x10, b"\x02")
    assert made[-1].sent[-1].data == b"\x02"
    assert all(b._is_shutdown for b in made[:-1])  # every failed bus was shut down
    assert "Transmit buffer full" in bus.last_error


def test_backoff_restarts_after_a_healthy_period():
    clock, broken = Clock(), [False]
    bus, _ = _bus(clock, broken, error_threshold=1)
    for cycle in range(2):
        broken[0] = True
        bus.send(1, b"")
        assert bus.health is BusHealth.BUS_OFF
        assert bus.next_reopen_s == pytest.approx(clock.t + 0.1), cycle
        broken[0] = False
        clock.t = bus.next_reopen_s
        bus.service()
        assert bus.health is BusHealth.ACTIVE
        clock.t += 0.8  # healthy for backoff_max_s


def test_receive_failures_count_too_and_never_raise():
    clock, broken = Clock(), [True]
    bus, _ = _bus(clock, broken, error_threshold=2)
    assert bus.receive() == [] and bus.receive() == []
    assert bus.stats.rx_failed == 2 and bus.health is BusHealth.BUS_OFF


def test_error_frames_drive_error_passive_and_report_bus_off():
    clock, broken = Clock(), [False]
    bus, made = _bus(clock, broken, passive_clear_s=1.0)
    passive = can.Message(
        is_error_frame=True,
        arbitration_id=CAN_ERR_CRTL,
        data=bytes([0, CAN_ERR_CRTL_TX_PASSIVE, 0, 0, 0, 0, 0, 0]),
    )
    data = can.Message(arbitration_id=0x21, data=b"\x01\x00\x00\x00")
    made[-1].inbox += [passive, data]
    assert [m.arbitration_id for m in bus.receive()] == [0x21]  # error frames are consumed
    assert bus.health is BusHealth.ERROR_PASSIVE and bus.stats.error_passive_events == 1
    active = can.Message(
        is_error_frame=True,
        arbitration_id=CAN_ERR_CRTL,
        data=bytes([0, CAN_ERR_CRTL_ACTIVE, 0, 0, 0, 0, 0, 0]),
    )
    made[-1].inbox.append(active)
    bus.receive()
    assert bus.health is BusHealth.ACTIVE
    made[-1].inbox.append(passive)
    bus.receive()
    clock.t = 1.5  # no error frames for passive_clear_s: error-passive is over
    bus.service()
    assert bus.health is BusHealth.ACTIVE
    made[-1].inbox.append(can.Message(is_error_frame=True, arbitration_id=CAN_ERR_BUSOFF))
    bus.receive()
    assert bus.health is BusHealth.BUS_OFF_REPORTED and bus.stats.error_frames == 4
    assert bus.is_open and bus.stats.bus_off_reports == 1  # a report, not yet bus-off


BUS_OFF_FRAME = can.Message(is_error_frame=True, arbitration_id=CAN_ERR_BUSOFF)
DATA_FRAME = can.Message(arbitration_id=0x21, data=b"\x01\x00\x00\x00\x00")


def test_a_bus_off_report_is_refuted_by_a_data_frame_and_the_bus_stays_open():
    clock, broken = Clock(), [False]
    bus, made = _bus(clock, broken)
    made[-1].inbox += [BUS_OFF_FRAME]
    assert bus.receive() == [] and bus.health is BusHealth.BUS_OFF_REPORTED
    assert bus.send(0x10, b"\x01")  # the host goes on sending (the backend sends the hold)
    made[-1].inbox += [DATA_FRAME]
    assert [m.arbitration_id for m in bus.receive()] == [0x21]
    assert bus.health is BusHealth.ACTIVE and len(made) == 1  # never closed
    assert (bus.stats.bus_off_reports, bus.stats.bus_off_refuted) == (1, 1)
    assert bus.stats.bus_off_events == 0 and "refuted" in bus.last_error
    made[-1].inbox += [BUS_OFF_FRAME, DATA_FRAME]  # a forged frame among the traffic
    bus.receive()
    assert bus.health is BusHealth.ACTIVE and bus.stats.bus_off_refuted == 2


def test_a_bus_off_report_is_confirmed_by_failing_sends():
    clock, broken = Clock(), [False]
    bus, made = _bus(clock, broken, error_threshold=3)
    made[-1].inbox += [BUS_OFF_FRAME]
    bus.receive()
    broken[0] = True  # the controller really is off the bus
    for _ in range(3):
        assert not bus.send(0x10, b"\x01")
    assert bus.health is BusHealth.BUS_OFF and not bus.is_open
    broken[0] = False
    clock.t += 0.1
    bus.service()
    assert bus.health is BusHealth.ACTIVE and bus.stats.reopens == 1


@pytest.mark.parametrize(
    ("state", "health"),
    [
        (can.BusState.ACTIVE, BusHealth.ACTIVE),
        (can.BusState.PASSIVE, BusHealth.ERROR_PASSIVE),
        (can.BusState.ERROR, BusHealth.BUS_OFF),
    ],
)
def test_an_interface_that_reports_its_state_decides_a_bus_off_report_at_once(state, health):
    clock, states = Clock(), [can.BusState.ACTIVE]
    made: list[StatefulBus] = []

    def opener():
        made.append(StatefulBus([False], states))
        return made[-1]

    bus = CanBus(opener, clock, backoff_initial_s=0.1)
    bus.open()
    states[0] = state
    made[-1].inbox.append(BUS_OFF_FRAME)
    bus.receive()  # decided within the same receive, before the backend sends anything
    assert bus.health is health
    assert bus.stats.bus_off_refuted == (health is not BusHealth.BUS_OFF)


def test_interface_state_is_polled_when_the_interface_reports_one():
    clock, state = Clock(), [can.BusState.ACTIVE]
    bus = CanBus(lambda: StatefulBus([False], state), clock, backoff_initial_s=0.1)
    bus.open()
    state[0] = can.BusState.PASSIVE
    bus.service()
    assert bus.health is BusHealth.ERROR_PASSIVE
    state[0] = can.BusState.ACTIVE
    bus.service()
    assert bus.health is BusHealth.ACTIVE
    state[0] = can.BusState.ERROR
    bus.service()
    assert bus.health is BusHealth.BUS_OFF


def test_a_failing_reopen_is_retried_later_not_raised():
    clock, fail = Clock(), [False]
    made = []

    def opener():
        if fail[0]:
            raise can.CanInitializationError("no such device")
        made.append(FlakyBus([False]))
        return made[-1]

    bus = CanBus(opener, clock, backoff_initial_s=0.1, backoff_max_s=1.0, error_threshold=1)
    bus.open()
    made[-1].broken[0] = True
    bus.send(1, b"")
    fail[0] = True
    clock.t = 0.1
    bus.service()
    assert bus.health is BusHealth.BUS_OFF and "no such device" in bus.last_error
    assert bus.next_reopen_s == pytest.approx(0.3)
    fail[0] = False
    clock.t = bus.next_reopen_s
    bus.service()
    assert bus.health is BusHealth.ACTIVE and bus.stats.reopens == 1


def test_opening_a_missing_interface_is_a_typed_init_error():
    with pytest.raises(CanInitError, match="cannot open CAN bus"):
        CanBus(lambda: can.Bus(interface="no-such-interface", channel="x"), Clock()).open()


def test_frames_go_to_listeners_both_ways():
    channel = f"bus-listen-{uuid.uuid4().hex}"
    other = can.Bus(interface="virtual", channel=channel)
    got: list[can.Message] = []

    class Collect(can.Listener):
        def on_message_received(self, msg):
            got.append(msg)

    bus = CanBus(
        lambda: can.Bus(interface="virtual", channel=channel), Clock(), listeners=[Collect()]
    )
    bus.open()
    try:
        bus.send(0x42, b"\x01\x02", timestamp=1.5)
        other.send(can.Message(arbitration_id=0x43, data=b"\x03", is_extended_id=False))
        assert [m.arbitration_id for m in bus.receive()] == [0x43]
        assert [(m.arbitration_id, m.is_rx) for m in got] == [(0x42, False), (0x43, True)]
        assert got[0].timestamp == 1.5
    finally:
        bus.close()
        other.shutdown()


@pytest.mark.parametrize(
    ("exc", "typed"),
    [
        (can.CanInitializationError("x"), CanInitError),
        (can.CanInterfaceNotImplementedError("x"), CanInitError),
        (can.CanTimeoutError("x"), CanTimeoutError),
        (can.CanOperationError("x"), CanOperationError),
        (OSError(100, "Network is down"), CanOperationError),
    ],
)
def test_python_can_errors_translate_to_the_typed_hierarchy(exc, typed):
    out = translate(exc)
    assert isinstance(out, typed) and isinstance(out, CrawlerCanError)
    assert "x" in str(out) or "Network is down" in str(out)
