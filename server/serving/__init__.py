"""Serving: a transport-free core over a session store, a cross-session micro-batcher, and thin
gRPC and ZeroMQ adapters. Import the pieces from their modules (torch loads only where needed)."""
