use super::*;
use crate::history::store::tests::{small_store, temp_dir};
use std::path::PathBuf;
use std::process::Command;

fn judge_args() -> JudgeArgs {
    JudgeArgs { threshold: 0.05, z: crate::history::changepoint::DEFAULT_Z, window: 20, metric: json::GPU_FRAME.into() }
}

/// The browser the site test drives: `LOUPE_CHROMIUM`, else Debian's `chromium`.
fn chromium() -> Option<PathBuf> {
    if let Ok(p) = std::env::var("LOUPE_CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    std::env::var_os("PATH")
        .into_iter()
        .flat_map(|p| std::env::split_paths(&p).collect::<Vec<_>>())
        .map(|d| d.join("chromium"))
        .find(|p| p.is_file())
}

/// Crawls the site from index.html in an iframe (file URLs share an origin
/// with --allow-file-access-from-files): per page its title and the plots
/// the browser laid out with real size and content; every local link and
/// image that does not load is BROKEN.
const HARNESS: &str = r#"<!DOCTYPE html><html><body><pre id="out">pending</pre>
<iframe id="f" style="width:1200px;height:900px"></iframe><script>
const out = [], f = document.getElementById('f');
const queue = [new URL('SITE/index.html', location.href).href], seen = new Set();
const load = u => new Promise(r => { f.onload = () => { let d = null; try { d = f.contentDocument; } catch (e) {} r(d); }; f.src = u; });
const exists = u => { const x = new XMLHttpRequest(); try { x.open('GET', u, false); x.send(); return true; } catch (e) { return false; } };
(async () => {
  while (queue.length) {
    const u = queue.shift();
    if (seen.has(u)) continue;
    seen.add(u);
    const d = await load(u);
    if (!d || !d.body || !d.title) { out.push('BROKEN ' + u); continue; }
    const plots = [...d.querySelectorAll('.plot svg')].filter(s => {
      const b = s.getBoundingClientRect();
      return b.width > 100 && b.height > 50 && s.querySelectorAll('line, polyline, path, circle, rect, text').length > 20;
    }).length;
    out.push('PAGE ' + u.split('/').pop() + ' plots=' + plots);
    for (const a of d.querySelectorAll('a[href], img[src]')) {
      const h = a.getAttribute('href') || a.getAttribute('src');
      if (/^[a-z]+:/i.test(h) || h.startsWith('#')) continue;
      const t = new URL(h, d.URL).href.split('#')[0];
      if (t.endsWith('.html')) { if (!seen.has(t)) queue.push(t); }
      else if (!exists(t)) out.push('BROKEN ' + t);
    }
  }
  out.push('DONE');
  document.getElementById('out').textContent = out.join('\n');
})();
</script></body></html>
"#;

/// The harness's report for the site in `dir/site`.
fn crawl(browser: &Path, dir: &Path) -> Vec<String> {
    let harness = dir.join("harness.html");
    std::fs::write(&harness, HARNESS.replace("SITE", "site")).unwrap();
    let out = Command::new("timeout")
        .arg("60")
        .arg(browser)
        .args(["--headless", "--no-sandbox", "--disable-gpu", "--allow-file-access-from-files"])
        .args(["--virtual-time-budget=10000", "--dump-dom"])
        .arg(format!("--user-data-dir={}", dir.join("profile").display()))
        .arg(format!("file://{}", harness.display()))
        .output()
        .expect("running chromium");
    let dom = String::from_utf8_lossy(&out.stdout);
    let report = dom.split("<pre id=\"out\">").nth(1).and_then(|s| s.split("</pre>").next()).unwrap_or("");
    assert!(
        report.contains("DONE"),
        "chromium did not finish the crawl: status {:?}, {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    report.lines().map(String::from).collect()
}

#[test]
fn site_renders_from_a_small_store_and_marks_the_step() {
    let dir = temp_dir("site-render");
    let store_dir = dir.join("store");
    small_store(&store_dir, 1.15);
    let pages = render(&store_dir, &dir.join("site"), &judge_args()).unwrap();
    assert_eq!(pages.len(), 3);
    let all = store::load(&store_dir).unwrap();
    let plain = all.iter().find(|s| s.key.scenario == "plain").unwrap();
    let text = std::fs::read_to_string(dir.join("site").join(page_name(plain))).unwrap();
    assert_eq!(text.matches("<svg").count(), 1, "the base has its metric only");
    assert!(
        text.contains("The latest commit regressed: since <code>08c0ffeec0</code>"),
        "the step at commit 8: {text}"
    );
    assert!(text.contains("fails: ") && text.contains("gpu_frame"), "compare with commit 7 fails at commit 8");
    let boxed = all.iter().find(|s| s.key.scenario == "plain-box").unwrap();
    let text = std::fs::read_to_string(dir.join("site").join(page_name(boxed))).unwrap();
    assert_eq!(text.matches("<svg").count(), 2, "the variant has its ratios too");
    assert!(text.contains(&format!("<a href=\"{}\">plain</a>", page_name(plain))), "links its base");
    // A metric no commit has leaves its plot out, and the site still renders.
    let other = JudgeArgs { metric: "edit".into(), ..judge_args() };
    render(&store_dir, &dir.join("site-edit"), &other).unwrap();
    let text = std::fs::read_to_string(dir.join("site-edit").join(page_name(plain))).unwrap();
    assert!(text.contains("No commit of this series has <code>edit</code>") && !text.contains("<svg"));
    let index = std::fs::read_to_string(dir.join("site/index.html")).unwrap();
    assert!(index.contains("Latest regressions and improvements") && index.contains(&page_name(plain)));
    assert!(!index.contains("<script"), "no script on the pages");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The site in a headless browser: every page loads, its plots are laid
/// out, every local link resolves; and a removed page is found broken.
#[test]
fn site_opens_in_headless_chromium_with_plots_and_working_links() {
    let Some(browser) = chromium() else {
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "chromium is missing: ci/setup installs Debian's chromium package, which this test needs under CI"
        );
        eprintln!("SKIPPED site_opens_in_headless_chromium…: no chromium on PATH (install it, or set LOUPE_CHROMIUM)");
        return;
    };
    let dir = temp_dir("site-chromium");
    small_store(&dir.join("store"), 1.15);
    render(&dir.join("store"), &dir.join("site"), &judge_args()).unwrap();
    let report = crawl(&browser, &dir);
    let pages: Vec<&String> = report.iter().filter(|l| l.starts_with("PAGE ")).collect();
    assert_eq!(pages.len(), 3, "{report:?}");
    assert!(report.iter().all(|l| !l.starts_with("BROKEN")), "{report:?}");
    let plots =
        |page: &str| pages.iter().find(|l| l.contains(page)).map(|l| l.rsplit("plots=").next().unwrap().to_string());
    assert_eq!(plots("index.html").as_deref(), Some("0"), "{report:?}");
    let all = store::load(&dir.join("store")).unwrap();
    for (scenario, n) in [("plain", "1"), ("plain-box", "2")] {
        let s = all.iter().find(|s| s.key.scenario == scenario).unwrap();
        assert_eq!(plots(&page_name(s)).as_deref(), Some(n), "{scenario}: {report:?}");
    }
    // The crawl sees a link that does not resolve.
    let plain = all.iter().find(|s| s.key.scenario == "plain").unwrap();
    std::fs::remove_file(dir.join("site").join(page_name(plain))).unwrap();
    let report = crawl(&browser, &dir);
    assert!(report.iter().any(|l| l.starts_with("BROKEN") && l.ends_with(&page_name(plain))), "{report:?}");
    let _ = std::fs::remove_dir_all(&dir);
}
