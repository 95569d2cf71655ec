# q at 0.5, 1, 2% strain (200 kPa, 0 and 3 layers) from the curves beside this file, with the lab's.
import csv,sys
def qat(path, e):
    rows=list(csv.DictReader(open(path)))
    pts=[(float(r['axial_strain']),float(r['deviator_stress_kPa'])) for r in rows]
    for (e0,q0),(e1,q1) in zip(pts,pts[1:]):
        if e1>=e: return q0+(q1-q0)*(e-e0)/(e1-e0)
    return pts[-1][1]
lab={0:{},3:{}}
for r in csv.DictReader(l for l in open('objectives/data/seed_lab_curves.csv') if not l.startswith('#')):
    if float(r['sigma3_kPa'])==200 and int(r['layers']) in (0,3): lab[int(r['layers'])][round(float(r['axial_strain']),4)]=float(r['deviator_stress_kPa'])
print('| scale | plain q at 0.5 / 1 / 2% | 3 layers | gain |')
for s in ['3','2','1.5','1']:
    a=[qat(f'docs/studies/resolution_grid_gain/scale{s}_layers0.csv',e) for e in (0.005,0.01,0.02)] if s!='2' else [qat(f'docs/studies/resolution_grid_gain/scale2_layers0.csv',e) for e in (0.005,0.01,0.02)]
    b=[qat(f'docs/studies/resolution_grid_gain/scale{s}_layers3.csv',e) for e in (0.005,0.01,0.02)] if s!='2' else [qat(f'docs/studies/resolution_grid_gain/scale2_layers3.csv',e) for e in (0.005,0.01,0.02)]
    print('|',s,'|', ' / '.join('%.0f'%x for x in a),'|',' / '.join('%.0f'%x for x in b),'|',' / '.join('%+.0f'%(y-x) for x,y in zip(a,b)),'|')
print('| lab |', ' / '.join('%.0f'%lab[0][e] for e in (0.005,0.01,0.02)),'|',' / '.join('%.0f'%lab[3][e] for e in (0.005,0.01,0.02)),'|',' / '.join('%+.0f'%(lab[3][e]-lab[0][e]) for e in (0.005,0.01,0.02)))
