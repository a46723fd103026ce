"""Cooperative path following: graphs (sec. 2.2), event-triggered consensus (eqs. 39-48, Alg. 1),
typed messages and an in-process network bus with latency, loss and rate limits."""
