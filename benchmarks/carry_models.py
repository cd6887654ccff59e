"""The model comparison behind usdemo.carry.learn (benchmarks/README.md, "Carry layers").

    USDEMO_DATA=/work/shared/data OPENBLAS_NUM_THREADS=1 N=40 python benchmarks/carry_models.py KIND:LAMBDA,... \
        benchmarks/cases/bandai-dataset-1.toml benchmarks/cases/bandai-dataset-2.toml

KIND: lin (linear kernel ridge on y - x), beta (the same with a per-part coefficient as prior),
zero (linear ridge on y), rbf / rbfn / rbfw (Gaussian kernel, median bandwidth x 1, 1/4, 4). Each
runs on N other-action cases (spread as usdemo evaluate --subset) with the case's style left out
of the library, beside relation-aware without a layer and the oracle (the style's own parts in C).
The prototype the shipped model was chosen with: it rebuilds the prediction here, outside usdemo.
"""
import time, sys, statistics, dataclasses
import numpy as np
from usdemo.carry import library, learn, validate, transfer as ct
from usdemo.evaluate import cases as cm, runner
from usdemo import rotations as rot
from usdemo.emotion_transfer import extract, apply as eapply
lib=library.load_library('benchmarks/library/bandai.toml')
meas=learn.measure_library(lib, hash_sources=False)
by=meas.by_style
J=len(meas.joints)
def feat(sp):  # whole-body vector, per part
    v=sp.vectors
    return {'offset': (v['posture']+v['lean']).ravel(), 'amplitude': v['amplitude'].mean(axis=1), 'timing': v['timing'].ravel()}
def sessof(k): return k.split('/')[0]
def predict(A,C,x,skip,lam,kind='lin'):
    styles=[s for s in by if s not in skip and A in by[s] and C in by[s]]
    X={p: np.stack([feat(by[s][A])[p] for s in styles]) for p in ('offset','amplitude','timing')}
    Y={p: np.stack([feat(by[s][C])[p] for s in styles]) for p in ('offset','amplitude','timing')}
    sc={p: np.sqrt(np.mean(X[p]**2))+1e-9 for p in X}
    Xf=np.concatenate([X[p]/sc[p] for p in X],axis=1); xf=np.concatenate([x[p]/sc[p] for p in X])
    n=len(styles)
    if kind.startswith('rbf'):
        D2=((Xf[:,None]-Xf[None])**2).sum(-1); h2=np.median(D2[D2>0])*{'rbf':1,'rbfn':0.25,'rbfw':4}[kind]
        G=np.exp(-D2/(2*h2)); k=np.exp(-((Xf-xf)**2).sum(-1)/(2*h2)); lam_=lam
    else:
        G=Xf@Xf.T; k=Xf@xf; lam_=lam*np.trace(G)/n
    out={}
    for p in X:
        a=np.linalg.solve(G+lam_*np.eye(n), k)
        if kind=='zero':
            out[p]=Y[p].T@a
        elif kind=='beta':
            sxy=float((X[p]*Y[p]).sum()); sxx=float((X[p]**2).sum()); m=sxx/n
            b=(sxy+m)/(sxx+m)
            out[p]=b*x[p]+(Y[p]-b*X[p]).T@a
        else:
            out[p]=x[p]+(Y[p]-X[p]).T@a
    return out
def with_parts(comp, y):
    off=y['offset'].reshape(J,4)
    v=dict(comp.values)
    v['offset']=rot.normalize(rot.exp(off[:,:3])); v['twist_offset']=np.where(np.linalg.norm(comp.value('bone_axis'),axis=1)>0.5, off[:,3], 0.0)
    g=np.exp(y['amplitude']); v['amp']=g[:,None,None]*np.eye(3)[None]; v['gains']=np.repeat(g[:,None],3,1)
    v['profile_emotional']=v['profile_neutral']
    return dataclasses.replace(comp, values=v, frame_ratio=float(np.exp(y['timing'][0])))
from usdemo.carry.parts import of_component
def method(mode, case, lam):
    def run(b,e,t):
        comp=extract(b,e,estimator='relation-aware')
        A=case.group.split()[1]; C=case.group.split()[3]
        pc=of_component(comp)
        x={'offset': (pc.vector('posture')+pc.vector('lean')).ravel(), 'amplitude': pc.vector('amplitude').mean(axis=1), 'timing': np.array([pc.timing])}
        skip=validate.left_out_for(meas, case.style) if mode=='loso' else []
        if mode=='oracle':
            key=case.group.split()[0]+'/'+case.style
            y=feat(by[key][C])
        else:
            y=predict(A,C,x,skip,lam[1],lam[0])
        return eapply(with_parts(comp,y), t, params={'relation':1.0})
    return run
lams=[(a.split(':')[0], float(a.split(':')[1])) for a in sys.argv[1].split(',')]
def extra(case):
    out=[('oracle', method('oracle',case,0))]
    out+=[(f'loso-{l[0]}-{l[1]:g}', method('loso',case,l)) for l in lams]
    return out
names=['oracle']+[f'loso-{l[0]}-{l[1]:g}' for l in lams]
cs=[c for f in sys.argv[2:] for c in cm.load_cases(f) if c.relation=='other']
cs=cm.subset(cs, int(__import__("os").environ.get("N","40")))
run=runner.run_cases(cs, ['relation-aware'], dtw=False, extra=extra, extra_names=names)
d={}
for r in run.rows: d.setdefault((r['group'],r['method']),[]).append(r['gap_closed'])
for k,v in sorted(d.items()): print(k, round(statistics.median(v),3), len(v))
errs=set(r["error"][:200] for r in run.rows if r["error"]); print(list(errs)[:5])
allm={}
for r in run.rows: allm.setdefault(r['method'],[]).append(r['gap_closed'])
for k,v in allm.items(): print('ALL',k, round(statistics.median(v),3))
