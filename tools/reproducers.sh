#!/usr/bin/env bash
# The reproducers of issue 25 (bad or huge inputs to the command): run from anywhere with sphsw_ti importable.
# Each line: exit code, wall s and peak RSS (kB), stderr line count, first stderr line, leftovers.
cd "$(mktemp -d)"
W=$PWD
r() {  # r NAME CMD...
  local name=$1; shift
  rm -rf out; /usr/bin/time -f "%e %M" -o .t timeout 120 "$@" > .o 2> .e; local rc=$?
  local t=$(cat .t | tail -1); local err=$(grep -v "^\[Taichi\]" .e | head -1 | cut -c1-150)
  local nl=$(grep -vc "^\[Taichi\]" .e); local left=$(ls -A out 2>/dev/null | tr '\n' ' ')
  printf '%-28s rc=%-3s wall/rss=%-14s lines=%s left=[%s] %s\n' "$name" "$rc" "$t" "$nl" "$left" "$err"
}
S="python -m sphsw_ti.cli"
r sweep_1e9 $S sweep stoker --param h_left=1.5:2.5:1000000000
r sweep_1e8 $S sweep stoker --param h_left=1.5:2.5:100000000
r frames_1e8 $S run stoker --frames 100000000 --t-end 0.01
printf '[case]\nbase = "stoker"\nn = 1000000000\n' > n.toml; cat "$(python -c 'import sphsw_ti.io.cases as c;print(c.find("stoker"))')" | sed 's/^n = .*/n = 1000000000/' > n.toml
r case_n_1e9 $S run ./n.toml
cat "$(python -c 'import sphsw_ti.io.cases as c;print(c.find("stoker"))')" > g.toml; printf '\n[gauges]\nx = [5.0]\nevery = 1e-9\n' >> g.toml
r gauges_every_1e-9 $S run ./g.toml
r ensemble_n_1e9 python -c "import sphsw_ti; sphsw_ti.Ensemble([{}], n=10**9)"
python - <<'P'
import numpy as np
x = np.linspace(0, 10, 2_000_000); np.savetxt("big.csv", np.c_[x, 0.1*np.sin(x)], delimiter=",", header="x,Z", comments="", fmt="%.9g")
P
r read_2M_rows python -c "from sphsw_ti.io import profiles; p = profiles.load('big.csv'); print(p.has('Z'))"
printf 'problem = "os:_exit"\n[parameters]\nstatus = 7\n' > exit.toml
r case_code $S run ./exit.toml
sed 's/^manning = .*/manning = 1e300/' "$(python -c 'import sphsw_ti.io.cases as c;print(c.find("macdonald_subcritical"))')" > m.toml; grep -q "manning = 1e300" m.toml || echo "no manning key"
r manning_1e300 $S run ./m.toml --n 50 --t-end 0.01
r t_end_1e-300 $S run stoker --n 50 --t-end 1e-300
r plot_times_1e9 bash -c "$S run stoker --n 60 --t-end 1 --out o1 >/dev/null 2>&1; $S plot o1/stoker.npz --times 1.4 1e9"
r verbose $S run stoker --verbose --n 60 --t-end 0.01
r seed_neg $S sweep stoker --param h_left=1.5:2.5:3 --design random --seed -1
r scheduler_http bash -c "python -m http.server 18765 >/dev/null 2>&1 & P=\$!; sleep 1; timeout 60 $S sweep stoker --param h_left=1.5,2 --scheduler tcp://127.0.0.1:18765; rc=\$?; kill \$P; exit \$rc"
r api_run_at python -c "import sphsw_ti; s=sphsw_ti.Simulation((0,1),50); s.run(0.1, at=5.0, callback=lambda s: None)"
r api_ens_run python -c "import sphsw_ti; e=sphsw_ti.Ensemble([{},{}], n=50); e.run([.1,.2,.3])"
r api_scalars python -c "import sphsw_ti; e=sphsw_ti.Ensemble([{},{}], n=50); e.scalars('bogus')"
r api_far_field python -c "import sphsw_ti; s=sphsw_ti.Simulation((0,1),50,bc='transmissive'); s.set_far_field((1.0,))"
r api_h0_none python -c "import sphsw_ti; sphsw_ti.Simulation((0,1),50,h0=None)"
r api_h0_str python -c "import sphsw_ti; sphsw_ti.Simulation((0,1),50,h0='1.0')"
r api_rain_true python -c "import sphsw_ti; sphsw_ti.Simulation((0,1),50,rain=True)"
r api_rain_1e300 python -c "import sphsw_ti; sphsw_ti.Simulation((0,1),50,rain=1e300)"
r api_reentrant python -c "import sphsw_ti; s=sphsw_ti.Simulation((0,1),50); s.run(0.2, callback=lambda s: s.run(0.25))"
python - <<'P'
import numpy as np
x = np.linspace(0, 50, 101)
np.savetxt("xzh.csv", np.c_[x, 0*x, np.where(x < 25, 1.5, 0.5)], delimiter=",", header="x,Z,H", comments="", fmt="%.9g")
np.savetxt("xz.csv", np.c_[x, 0.05*np.exp(-(x-30)**2)], delimiter=",", header="x,Z", comments="", fmt="%.9g")
P
src="$(python -c 'import sphsw_ti.io.cases as c;print(c.find("stoker"))')"
for f in xzh xz; do cp "$src" $f.toml; printf '\n[topography]\nfile = "%s.csv"\n' $f >> $f.toml; r stoker_topo_$f bash -c "$S run ./$f.toml --n 100 --t-end 0.5 && python -c \"import json;d=json.load(open('out/$f.json'));print({k:v for k,v in d.items() if 'err' in k or 'exact' in k})\""; cat .o | tail -1; done
