// Promise-based client of worker.js: call(type, args, transfer, onProgress) → the reply, or an
// Error with the worker's message (name LongMotionError for the package's errors). restart()
// terminates the worker (every pending call rejects with CancelledError) and starts a new one.
// onCrash(message) is called when the worker dies or reports a fatal (wasm abort) error.

export class CancelledError extends Error {
  constructor(message = 'cancelled') {
    super(message);
    this.name = 'CancelledError';
  }
}

export class CoreClient {
  /** url: worker.js; early: a Worker already started on that URL (index.html), or undefined */
  constructor(url, early) {
    this.url = url;
    this.next = 1;
    this.pending = new Map();
    this.onCrash = null;
    this.attach(early || this.spawn());
  }

  spawn() { return new Worker(this.url, { type: 'module' }); }

  attach(w) {
    this.worker = w;
    w.onmessage = (e) => {
      const d = e.data;
      const p = this.pending.get(d.id);
      if (!p) return;
      if (d.type === 'progress') { p.onProgress?.(d.stage, d.fraction); return; }
      this.pending.delete(d.id);
      if (d.ok) p.resolve(d);
      else {
        const err = new Error(d.error);
        if (d.errorName) err.name = d.errorName;
        p.reject(err);
        if (d.fatal) this.onCrash?.(d.error);
      }
    };
    w.onerror = (e) => {
      e.preventDefault?.();
      const msg = e.message || 'worker error (failed to load worker.js or ../wasm/index.mjs?)';
      this.rejectAll(new Error(msg));
      this.onCrash?.(msg);
    };
    w.onmessageerror = () => this.rejectAll(new Error('worker message could not be decoded'));
  }

  rejectAll(err) {
    const all = [...this.pending.values()];
    this.pending.clear();
    for (const p of all) p.reject(err);
  }

  call(type, args = {}, transfer = [], onProgress) {
    const id = this.next++;
    return new Promise((resolve, reject) => {
      this.pending.set(id, { resolve, reject, onProgress });
      try { this.worker.postMessage({ id, type, ...args }, transfer); } catch (e) { this.pending.delete(id); reject(e); }
    });
  }

  restart() {
    this.worker.terminate();
    this.rejectAll(new CancelledError('synthesize: cancelled'));
    this.attach(this.spawn());
  }
}
