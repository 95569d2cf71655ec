// The body of StepPairLanes (pair_lanes.h), compiled twice: for AVX2 and
// for plain x86-64 (each 4-lane operation as two SSE2 halves). Included
// inside a namespace of its own in each translation unit, so nothing here
// leaks into the rest of the program compiled for another instruction set.
// Every expression mirrors one of the scalar law's (contact_law.h,
// linear_contact.h, parallel_bond.h, pair_kinematics.h, vec3.h) with the
// same operands in the same order: keep them in step.
// Requires before inclusion: <immintrin.h>, <cstdint>, "pair_lanes.h".

typedef double V __attribute__((vector_size(32)));
typedef decltype(V{} < V{}) M;  // lane masks: all ones or zero

#define LANES_INLINE [[gnu::always_inline]] inline

LANES_INLINE V Splat(double a) { return V{a, a, a, a}; }
LANES_INLINE V Select(M m, V a, V b) {  // a where m, else b (exact bits)
  return reinterpret_cast<V>((reinterpret_cast<M>(a) & m) | (reinterpret_cast<M>(b) & ~m));
}
LANES_INLINE V Sqrt(V a) {
#ifdef __AVX__
  return reinterpret_cast<V>(_mm256_sqrt_pd(reinterpret_cast<__m256d>(a)));
#else
  const __m128d lo = _mm_sqrt_pd(_mm_set_pd(a[1], a[0]));
  const __m128d hi = _mm_sqrt_pd(_mm_set_pd(a[3], a[2]));
  return V{lo[0], lo[1], hi[0], hi[1]};
#endif
}
LANES_INLINE V Abs(V a) {
  return reinterpret_cast<V>(reinterpret_cast<M>(a) & ~reinterpret_cast<M>(Splat(-0.0)));
}
LANES_INLINE bool Any(M m) { return (m[0] | m[1] | m[2] | m[3]) != 0; }

struct V3 {
  V x, y, z;
};
LANES_INLINE V3 Add(V3 a, V3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
LANES_INLINE V3 Sub(V3 a, V3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
LANES_INLINE V3 Neg(V3 a) { return {-a.x, -a.y, -a.z}; }
LANES_INLINE V3 Scale(V s, V3 a) { return {s * a.x, s * a.y, s * a.z}; }
LANES_INLINE V Dot(V3 a, V3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
LANES_INLINE V3 Cross(V3 a, V3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
LANES_INLINE V3 Select3(M m, V3 a, V3 b) {
  return {Select(m, a.x, b.x), Select(m, a.y, b.y), Select(m, a.z, b.z)};
}
const V3 kZero3{V{}, V{}, V{}};

// RotateIntoPlane (vec3.h), lane by lane.
LANES_INLINE V3 RotateIntoPlaneLanes(V3 v, V3 n) {
  const V old2 = Dot(v, v);
  const M zero = old2 == V{};
  const V c = Dot(v, n);
  const V3 p = Sub(v, Scale(c, n));
  const V s = (c * c) / old2;
  const M series = s <= Splat(1e-5);
  V3 r = Scale(Splat(1.0) + s * (Splat(0.5) + Splat(0.375) * s), p);
  const M exact = ~series & ~zero;
  if (Any(exact)) {  // a contact that turned more than ~0.2 deg in a step
    const V new2 = Dot(p, p);
    const V3 e = Select3(new2 == V{}, kZero3, Scale(Sqrt(old2 / new2), p));
    r = Select3(exact, e, r);
  }
  return Select3(zero, v, r);
}

template <class T>
LANES_INLINE V Gather(const T* a, const uint32_t* idx) {
  return V{static_cast<double>(a[idx[0]]), static_cast<double>(a[idx[1]]),
           static_cast<double>(a[idx[2]]), static_cast<double>(a[idx[3]])};
}
LANES_INLINE V3 Gather3(const double* x, const double* y, const double* z, const uint32_t* idx) {
  return {Gather(x, idx), Gather(y, idx), Gather(z, idx)};
}

// Four consecutive doubles at p (unaligned), and back.
LANES_INLINE V Load4(const double* p) {
  V v;
  __builtin_memcpy(&v, p, sizeof v);
  return v;
}
LANES_INLINE void Store4(double* p, V v) { __builtin_memcpy(p, &v, sizeof v); }
// The 4 x 4 transpose: four lanes' rows of four fields into four fields'
// vectors of four lanes (its own inverse).
LANES_INLINE void Transpose(V& a, V& b, V& c, V& d) {
  const V t0 = __builtin_shuffle(a, b, M{0, 4, 2, 6}), t1 = __builtin_shuffle(a, b, M{1, 5, 3, 7});
  const V t2 = __builtin_shuffle(c, d, M{0, 4, 2, 6}), t3 = __builtin_shuffle(c, d, M{1, 5, 3, 7});
  a = __builtin_shuffle(t0, t2, M{0, 1, 4, 5});
  b = __builtin_shuffle(t1, t3, M{0, 1, 4, 5});
  c = __builtin_shuffle(t0, t2, M{2, 3, 6, 7});
  d = __builtin_shuffle(t1, t3, M{2, 3, 6, 7});
}
// Fields of the lanes' ContactStates by 4-double rows: {fs, mr.x},
// {bond.fn, bond.fs}, {bond.mt, bond.mb}.
static_assert(sizeof(ContactState) == 14 * sizeof(double) && offsetof(ContactState, fs) == 0 &&
                  offsetof(ContactState, bond) == 48 && offsetof(BondLoads, fs) == 8 &&
                  offsetof(BondLoads, mt) == 32 && offsetof(BondLoads, mb) == 40,
              "the transposed loads read this layout");
LANES_INLINE void LoadRows(ContactState* const* sp, size_t offset, V& a, V& b, V& c, V& d) {
  a = Load4(reinterpret_cast<const double*>(reinterpret_cast<const char*>(sp[0]) + offset));
  b = Load4(reinterpret_cast<const double*>(reinterpret_cast<const char*>(sp[1]) + offset));
  c = Load4(reinterpret_cast<const double*>(reinterpret_cast<const char*>(sp[2]) + offset));
  d = Load4(reinterpret_cast<const double*>(reinterpret_cast<const char*>(sp[3]) + offset));
  Transpose(a, b, c, d);
}
LANES_INLINE void StoreRows(ContactState* const* sp, size_t offset, V a, V b, V c, V d) {
  Transpose(a, b, c, d);
  Store4(reinterpret_cast<double*>(reinterpret_cast<char*>(sp[0]) + offset), a);
  Store4(reinterpret_cast<double*>(reinterpret_cast<char*>(sp[1]) + offset), b);
  Store4(reinterpret_cast<double*>(reinterpret_cast<char*>(sp[2]) + offset), c);
  Store4(reinterpret_cast<double*>(reinterpret_cast<char*>(sp[3]) + offset), d);
}

void StepPairLanesImpl(const PairLanesJob& job, size_t k0, size_t k1) {
  const V dt = Splat(job.dt);
  for (size_t kb = k0; kb < k1; kb += 4) {
    const int nl = static_cast<int>(k1 - kb < 4 ? k1 - kb : 4);
    uint32_t ii[4], jj[4];
    uint8_t fl0[4];
    const PairParams* pp[4];
    ContactState* sp[4];
    for (int l = 0; l < 4; ++l) {
      // A short batch repeats its last pair: that lane computes and stores
      // the same values as the pair's own lane.
      const size_t k = kb + (l < nl ? l : nl - 1);
      ii[l] = job.row_of[k];
      jj[l] = job.col[k];
      fl0[l] = job.flags[k];
      pp[l] = &job.pair[job.group[ii[l]]][job.group[jj[l]]];
      sp[l] = &job.state[k];
    }
    // Most batches join one material (all plain clay): one load, broadcast.
    const bool one_pp = pp[0] == pp[1] && pp[0] == pp[2] && pp[0] == pp[3];
#define LANES_PARAM(field) \
  (one_pp ? Splat(pp[0]->field) : V{pp[0]->field, pp[1]->field, pp[2]->field, pp[3]->field})
    const V ri = Gather(job.radius, ii), rj = Gather(job.radius, jj);
    const V3 xi = Gather3(job.x, job.y, job.z, ii), xj = Gather3(job.x, job.y, job.z, jj);
    const V3 d = Sub(xj, xi);
    const V d2 = Dot(d, d);
    const V rsum = ri + rj;
    static_assert(kTouching == 1 && kBonded == 2, "the masks read these bits");
    const M bonded{-(fl0[0] >> 1 & 1), -(fl0[1] >> 1 & 1), -(fl0[2] >> 1 & 1), -(fl0[3] >> 1 & 1)};
    const M touching{-(fl0[0] & 1), -(fl0[1] & 1), -(fl0[2] & 1), -(fl0[3] & 1)};
    const M inter = bonded | (d2 < rsum * rsum);  // PairInteracts without effects
    M fail{}, overlapping{}, sliding{};
    V3 f = kZero3, m = kZero3, arm_i = kZero3, arm_j = kZero3;
    if (Any(inter)) {
      // Geometry and motion (MakePairGeometry, MakePairMotion).
      const V dist = Sqrt(d2);
      const V3 nrm = Scale(Splat(1.0) / dist, d);
      const V overlap = rsum - dist;
      arm_i = Scale(ri - Splat(0.5) * overlap, nrm);
      arm_j = Sub(arm_i, d);
      const V3 vi = Gather3(job.vx, job.vy, job.vz, ii), vj = Gather3(job.vx, job.vy, job.vz, jj);
      const V3 wi = Gather3(job.wx, job.wy, job.wz, ii), wj = Gather3(job.wx, job.wy, job.wz, jj);
      const V3 vrel = Sub(Add(vj, Cross(wj, arm_j)), Add(vi, Cross(wi, arm_i)));
      const V vn = Dot(vrel, nrm);
      const V3 vt = Sub(vrel, Scale(vn, nrm));
      const V3 wrel = Sub(wj, wi);
      const V3 ds = Scale(dt, vt);
      const V rmin = Select(rj < ri, rj, ri);  // std::min(ri, rj)
      const V inv_len = Splat(1.0) / (ri + rj);

      // The linear contact (StepPair's touching branch, EvaluateLinearContact).
      overlapping = overlap > V{};
      V3 fs0;
      V mrx;
      LoadRows(sp, 0, fs0.x, fs0.y, fs0.z, mrx);
      V3 fs_out = Select3(touching, kZero3, fs0);  // released, or never touching
      if (Any(overlapping)) {
        const V kn = (Splat(M_PI) * rmin * rmin * LANES_PARAM(modulus)) * inv_len;
        const V ks = kn * LANES_PARAM(inv_stiffness_ratio);
        V3 fs = RotateIntoPlaneLanes(Select3(touching, fs0, kZero3), nrm);
        const V fn = kn * overlap;
        fs = Add(fs, Scale(ks, ds));
        const V limit = LANES_PARAM(friction) * fn;
        const V f2 = Dot(fs, fs);
        sliding = f2 > limit * limit;
        if (Any(sliding & overlapping)) {
          const V cap = Select(f2 > V{}, limit / Sqrt(f2), V{});
          fs = Select3(sliding, Scale(cap, fs), fs);
        }
        f = Select3(overlapping, Sub(fs, Scale(fn, nrm)), kZero3);
        fs_out = Select3(overlapping, fs, fs_out);
      }
      fs_out = Select3(inter, fs_out, fs0);
      StoreRows(sp, 0, fs_out.x, fs_out.y, fs_out.z, mrx);

      // The parallel bond (BondStiffnessOf, IncrementBond, CheckBond).
      if (Any(bonded)) {
        V bfn, bmt;
        V3 bfs, bmb;
        LoadRows(sp, 48, bfn, bfs.x, bfs.y, bfs.z);
        LoadRows(sp, 80, bmt, bmb.x, bmb.y, bmb.z);
        const V radius = LANES_PARAM(bond_radius_multiplier) * rmin;
        const V area = Splat(M_PI) * radius * radius;
        const V inertia = Splat(0.25 * M_PI) * radius * radius * radius * radius *
                          LANES_PARAM(bond_bending_factor);
        const V polar = Splat(2.0) * inertia;
        const V knb = LANES_PARAM(bond_modulus) * inv_len;
        const V ksb = knb * LANES_PARAM(bond_inv_stiffness_ratio);
        const V wn = Dot(wrel, nrm);
        V3 nfs = RotateIntoPlaneLanes(bfs, nrm);
        V3 nmb = RotateIntoPlaneLanes(bmb, nrm);
        const V dn = dt * vn, dtw = dt * wn;
        const V3 dbend = Scale(dt, Sub(wrel, Scale(wn, nrm)));
        const V nfn = bfn + knb * area * dn;
        nfs = Add(nfs, Scale(ksb * area, ds));
        const V nmt = bmt + ksb * polar * dtw;
        nmb = Add(nmb, Scale(knb * inertia, dbend));
        const V beta = LANES_PARAM(strength.beta);
        const V t = LANES_PARAM(strength.tensile) * area - nfn;
        const V kt = beta * radius * area;
        const V ti = t * inertia;
        const M tensile = (t <= V{}) | (kt * kt * Dot(nmb, nmb) >= ti * ti);
        const V u =
            (LANES_PARAM(strength.cohesion) * area - nfn * LANES_PARAM(strength.tan_friction)) *
                polar -
            beta * Abs(nmt) * radius * area;
        const M shear = (u <= V{}) | (Dot(nfs, nfs) * polar * polar >= u * u);
        fail = bonded & (tensile | shear);
        const M intact = bonded & ~fail;
        f = Select3(intact, Add(f, Add(Scale(nfn, nrm), nfs)), f);
        m = Select3(intact, Add(m, Add(Scale(nmt, nrm), nmb)), m);
        // A failed bond's loads are cleared; an unbonded pair's left alone.
        const M keep = ~bonded;
        StoreRows(sp, 48, Select(intact, nfn, Select(keep, bfn, V{})),
                  Select(intact, nfs.x, Select(keep, bfs.x, V{})),
                  Select(intact, nfs.y, Select(keep, bfs.y, V{})),
                  Select(intact, nfs.z, Select(keep, bfs.z, V{})));
        StoreRows(sp, 80, Select(intact, nmt, Select(keep, bmt, V{})),
                  Select(intact, nmb.x, Select(keep, bmb.x, V{})),
                  Select(intact, nmb.y, Select(keep, bmb.y, V{})),
                  Select(intact, nmb.z, Select(keep, bmb.z, V{})));
        for (int l = 0; l < 4; ++l)
          if (fail[l] && !tensile[l]) fail[l] = 2;  // a shear failure
      }
    }
#undef LANES_PARAM
    const V3 ti = Add(Cross(arm_i, f), m);
    const V3 tj = Sub(Cross(arm_j, Neg(f)), m);
    double* o = job.out + 9 * (kb - k0);  // lane-major: 9 vectors of 4 per batch
    Store4(o, f.x);
    Store4(o + 4, f.y);
    Store4(o + 8, f.z);
    Store4(o + 12, ti.x);
    Store4(o + 16, ti.y);
    Store4(o + 20, ti.z);
    Store4(o + 24, tj.x);
    Store4(o + 28, tj.y);
    Store4(o + 32, tj.z);

    // What the vectors leave to each pair: flags, status, cleared histories.
    for (int l = 0; l < nl; ++l) {
      const size_t k = kb + l;
      ContactState& st = *sp[l];
      const uint8_t fl = fl0[l];
      if (!inter[l]) {
        if (fl & kTouching) {
          st = ContactState{};
          job.flags[k] = 0;
        }
        job.status[k - k0] = 0;
        continue;
      }
      uint8_t nf = fl;
      if (overlapping[l]) {
        if (!(fl & kTouching)) {
          st.mr = Vec3{};
          nf |= kTouching;
        }
        nf = sliding[l] ? (nf | kSliding) : (nf & ~kSliding);
      } else if (fl & kTouching) {
        st.mr = Vec3{};
        nf &= ~(kTouching | kSliding);
      }
      uint8_t status = 1;
      if (fail[l]) {
        nf &= ~kBonded;
        status |= static_cast<uint8_t>(fail[l] == 2 ? BondFailure::kShear : BondFailure::kTensile)
                  << 1;
      }
      if (nf != fl) job.flags[k] = nf;
      job.status[k - k0] = status;
    }
  }
}
