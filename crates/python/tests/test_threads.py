"""A Session is shared by several threads (the GIL is released during queries): the answers
are those of the same queries run one after the other."""

from concurrent.futures import ThreadPoolExecutor

PAPER_GOAL = [-0.23, 0.56, 0.64, -0.53, 0.66, 0.03]


def test_threads_agree(session):
    queries = [dict(goal=PAPER_GOAL, time=0.8 + 0.05 * i) for i in range(12)]
    serial = [session.deform(**q).to_json() for q in queries]
    with ThreadPoolExecutor(4) as pool:
        parallel = list(pool.map(lambda q: session.deform(**q).to_json(), queries))
    assert parallel == serial
