"""scipy peer timing on HIRES, ROBER and OREGO (DESIGN 7: beat scipy Radau/BDF by two orders of magnitude).

Run: python3 benches/peers/scipy_testset.py  (needs numpy and scipy). For each problem, scipy
method (Radau, BDF) and rtol (1e-4..1e-10), with atol = rtol * s (s as atol_scale in
paper-repro/src/work_precision.rs), prints one line
  problem method rtol scd=.. wall_ms=.. nfev=.. njev=.. nlu=..
where scd is against the reference final state and wall_ms the median of 3 runs.
Written from the test-set equations (Bari Test Set for IVP Solvers, release 2.3); the analytic
Jacobian is passed to scipy.
"""
import numpy as np, time
from scipy.integrate import solve_ivp

def hires_f(t,y):
    return [-1.71*y[0]+0.43*y[1]+8.32*y[2]+0.0007, 1.71*y[0]-8.75*y[1], -10.03*y[2]+0.43*y[3]+0.035*y[4],
            8.32*y[1]+1.71*y[2]-1.12*y[3], -1.745*y[4]+0.43*y[5]+0.43*y[6],
            -280*y[5]*y[7]+0.69*y[3]+1.71*y[4]-0.43*y[5]+0.69*y[6], 280*y[5]*y[7]-1.81*y[6], -280*y[5]*y[7]+1.81*y[6]]
def hires_jac(t,y):
    J=np.zeros((8,8))
    J[0,:3]=[-1.71,0.43,8.32]; J[1,:2]=[1.71,-8.75]; J[2,2:5]=[-10.03,0.43,0.035]; J[3,1:4]=[8.32,1.71,-1.12]
    J[4,4:7]=[-1.745,0.43,0.43]; J[5,3:8]=[0.69,1.71,-0.43-280*y[7],0.69,-280*y[5]]; J[6,5:8]=[280*y[7],-1.81,280*y[5]]
    J[7,5:8]=[-280*y[7],1.81,-280*y[5]]; return J

K1,K2,K3=0.04,3e7,1e4
def rober_f(t,y):
    return [-K1*y[0]+K3*y[1]*y[2], K1*y[0]-K3*y[1]*y[2]-K2*y[1]**2, K2*y[1]**2]
def rober_jac(t,y):
    return np.array([[-K1, K3*y[2], K3*y[1]], [K1, -K3*y[2]-2*K2*y[1], -K3*y[1]], [0, 2*K2*y[1], 0]])

S,Q,W=77.27,8.375e-6,0.161
def orego_f(t,y):
    return [S*(y[1]+y[0]*(1-Q*y[0]-y[1])), (y[2]-(1+y[0])*y[1])/S, W*(y[0]-y[2])]
def orego_jac(t,y):
    return np.array([[S*(1-2*Q*y[0]-y[1]), S*(1-y[0]), 0], [-y[1]/S, -(1+y[0])/S, 1/S], [W, 0, -W]])

# Reference final states. HIRES and ROBER: the published Bari test-set values, copied from
# shared/reference/test-set.md. OREGO has no entry there: this is the project's reference
# (models/src/testset/orego.rs, from validation/reference/orego_reference.py, 40-digit Radau IIA),
# the one `paper-repro simulate` reports reference_scd against; the published Bari value
# (0.1000814870318523e1, 0.1228178521549917e4, 0.1320554942846706e3) agrees with it to 12.8 digits.
PROBLEMS=[  # name, f, jac, y0, t_end, atol scale s, reference y(t_end)
    ("hires", hires_f, hires_jac, [1,0,0,0,0,0,0,0.0057], 321.8122, 1e-4,
     [0.7371312573325668e-3,0.1442485726316185e-3,0.5888729740967575e-4,0.1175651343283149e-2,
      0.2386356198831331e-2,0.6238968252742796e-2,0.2849998395185769e-2,0.2850001604814231e-2]),
    ("rober", rober_f, rober_jac, [1,0,0], 1e11, 1e-8,
     [0.2083340149701255e-7,0.8333360770334713e-13,0.9999999791665050]),
    ("orego", orego_f, orego_jac, [1,2,3], 360.0, 1.0,
     [1.0008148703185227,1228.178521549888,132.05549428465082]),
]
for name,f,jac,y0,tend,sc,ref in PROBLEMS:
  ref=np.array(ref)
  for m in ["Radau","BDF"]:
    for r in [1e-4,1e-6,1e-8,1e-10]:
      ts=[]
      for k in range(3):
        t0=time.perf_counter(); s=solve_ivp(f,(0,tend),y0,method=m,rtol=r,atol=r*sc,jac=jac); ts.append(time.perf_counter()-t0)
      e=np.max(np.abs(s.y[:,-1]-ref)/np.abs(ref)) if s.success else np.inf
      print(name, m, "%g"%r, "scd=%.2f"%(-np.log10(e)), "wall_ms=%.1f"%(1e3*sorted(ts)[1]),
            "nfev=%d"%s.nfev, "njev=%d"%s.njev, "nlu=%d"%s.nlu, flush=True)
