"""Does scipy's SuperLU release the GIL while factoring? The main thread counts in a
tight Python loop while a second thread factors a matrix that takes ~0.1-1 s; if the
GIL were held, the main thread would see a gap as long as the factorisation."""
import threading, time, sys, os
import numpy as np
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from scipy.sparse.linalg import splu
from common import load
case = load('er1k')
A = (case.G + 1j * 2 * np.pi * 3000 * case.C).tocsc()
t0 = time.perf_counter(); splu(A); one = time.perf_counter() - t0
done = False
def work():
    global done
    for _ in range(3):
        splu(A)  # COLAMD: fill 209k, slow on purpose
    done = True
th = threading.Thread(target=work)
stamps = []
th.start()
while not done:
    stamps.append(time.perf_counter())
    for _ in range(200):
        pass
th.join()
gaps = np.diff(stamps)
print(f"one splu {one*1e3:.0f} ms; main thread kept running: {len(stamps)} iterations, largest gap {gaps.max()*1e3:.1f} ms, "
      f"{(gaps > 0.05).sum()} gaps > 50 ms")
